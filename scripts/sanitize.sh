#!/usr/bin/env bash
# The whole test suite under AddressSanitizer and UndefinedBehaviorSanitizer (clang, -O2 -g),
# in its own build folder (build-asan). Any sanitizer report fails the test that triggered
# it (-fno-sanitize-recover: UBSan aborts instead of printing and going on).
#
#   bash scripts/sanitize.sh            # after bash scripts/setup.sh (it installs clang)
#
# About 6-10 minutes to build on 2 cores and 35 minutes to run (the rendered fault-injection
# tests take 4-8 minutes each under ASan): not part of the default test run.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build-asan
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
bash scripts/build-lock env CC=clang CXX=clang++ cmake -S . -B "$build" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O2 -g -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
  -DMVIO_BUILD_BENCH=OFF >/dev/null
bash scripts/build-lock cmake --build "$build" -j2
# halt_on_error: the first report ends the test; abort_on_error gives ctest a failing exit.
export ASAN_OPTIONS="halt_on_error=1:abort_on_error=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# The command-line tests wait this many times longer for a run (tests/testing/run_cli.h).
export MVIO_TEST_TIME_SCALE=10
ctest --test-dir "$build" --output-on-failure -j2 --timeout 1800
