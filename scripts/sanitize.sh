#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (clang, -O2 -g),
# in its own build folder (build-asan). Any sanitizer report fails the test that triggered
# it (-fno-sanitize-recover: UBSan aborts instead of printing and going on). The README's
# test command (b), and so CI, ends with it.
#
#   bash scripts/sanitize.sh            # after bash scripts/setup.sh (it installs clang)
#   bash scripts/sanitize.sh --full     # the synthetic renderer instrumented too
#
# About 11 minutes to build on 2 cores and 10 to run. The renderer (src/sim/renderer.cc,
# which makes the rendered tests' images) is compiled without the checks unless --full:
# instrumented, its per-pixel loops made the rendered tests 10-50x slower and the run 24
# minutes (docs/robustness.md, "Sanitizers").
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-asan
renderer=OFF
case "${1:-}" in
  "") ;;
  --full) renderer=ON ;;
  *) echo "usage: bash scripts/sanitize.sh [--full]" >&2; exit 2 ;;
esac
# MVIO_SANITIZE adds the flags to every target (CMakeLists.txt); the flag variables are reset
# so that a build folder configured by an older version of this script does not keep them.
bash scripts/build-lock env CC=clang CXX=clang++ cmake -S . -B "$build" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O2 -g -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="" -DCMAKE_EXE_LINKER_FLAGS="" -DMVIO_SANITIZE=address,undefined \
  -DMVIO_SANITIZE_RENDERER=$renderer \
  -DMVIO_BUILD_BENCH=OFF >/dev/null
bash scripts/build-lock cmake --build "$build" -j2
# halt_on_error: the first report ends the test; abort_on_error gives ctest a failing exit.
# malloc_context_size=8: allocation stacks of 8 frames instead of 30 (unwinding at every
# allocation cost the estimator tests a third of their time under ASan).
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_stack_use_after_return=1:malloc_context_size=8"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# The command-line tests wait this many times longer for a run (tests/testing/run_cli.h).
export MVIO_TEST_TIME_SCALE=10
ctest --test-dir "$build" --output-on-failure -j2 --timeout 1800
