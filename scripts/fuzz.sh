#!/usr/bin/env bash
# Fuzzes every reader of outside input (fuzz/*.cc, libFuzzer with AddressSanitizer and
# UndefinedBehaviorSanitizer): builds the targets in build-fuzz with clang, then runs each for
# SECONDS_PER_TARGET (default 60) from a seed corpus of the real EuRoC / TUM-VI fixtures and
# the regression inputs of tests/fixtures/fuzz_regressions. Prints one summary line per
# target and exits 1 if any target found a crash (the input is kept in its artifacts folder).
#
#   bash scripts/fuzz.sh [SECONDS_PER_TARGET]
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-60}"
build=build-fuzz
max_len=4096  # bytes; the seeds are cut to fit
fixtures=tests/fixtures
regressions=$fixtures/fuzz_regressions

# The libraries get coverage instrumentation and the sanitizers through the MVIO_SANITIZE
# option (as scripts/sanitize.sh; it adds -fno-sanitize-recover=undefined and
# -fno-omit-frame-pointer); fuzz/CMakeLists.txt adds -fsanitize=fuzzer (libFuzzer's main) to
# the targets. -O1 -g: fast enough, readable reports. CMAKE_CXX_FLAGS is emptied for build
# folders configured by earlier versions of this script, which passed the flags there.
bash scripts/build-lock env CC=clang CXX=clang++ cmake -S . -B "$build" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="" -DMVIO_SANITIZE=fuzzer-no-link,address,undefined \
  -DMVIO_FUZZ=ON -DMVIO_BUILD_TESTS=OFF -DMVIO_BUILD_BENCH=OFF >/dev/null

# The seed files of each target (cut to their first rows by seed()).
declare -A seeds=(
  [fuzz_euroc_imu]="$fixtures/euroc_mini/mav0/imu0/data.csv $fixtures/tumvi_mini/imu0/data.csv"
  [fuzz_euroc_ground_truth]="$fixtures/euroc_mini/mav0/state_groundtruth_estimate0/data.csv"
  [fuzz_euroc_image_list]="$fixtures/euroc_mini/mav0/cam0/data.csv"
  [fuzz_euroc_camera_yaml]="$fixtures/euroc_mini/mav0/cam0/sensor.yaml"
  [fuzz_kalibr_camchain]="$fixtures/tumvi_mini/calib/kalibr_imucam_chain.yaml"
  [fuzz_imu_yaml]="$fixtures/euroc_mini/mav0/imu0/sensor.yaml
                   $fixtures/tumvi_mini/calib/kalibr_imu_chain.yaml"
  [fuzz_trajectory]="$fixtures/euroc_mini/mav0/state_groundtruth_estimate0/data.csv
                     $fixtures/tumvi_mini/groundtruth/data.csv"
  [fuzz_run_config]=""  # no configuration among the fixtures: the regression inputs seed it
)
targets=(fuzz_euroc_imu fuzz_euroc_ground_truth fuzz_euroc_image_list fuzz_euroc_camera_yaml
         fuzz_kalibr_camchain fuzz_imu_yaml fuzz_trajectory fuzz_run_config)

echo "fuzz: building ${targets[*]} in $build"
if ! bash scripts/build-lock cmake --build "$build" -j2 --target "${targets[@]}" \
    >"$build/build.log" 2>&1; then
  tail -n 40 "$build/build.log"
  exit 2
fi

# The first lines of a file that fit in max_len (a seed longer than max_len would be cut
# mid-row by libFuzzer).
seed() {
  local src=$1 dst=$2
  if [ "$(wc -c <"$src")" -le "$max_len" ]; then
    cp "$src" "$dst"
  else
    head -c "$max_len" "$src" | sed '$d' >"$dst"
  fi
}

status=0
summary=()
for t in "${targets[@]}"; do
  work="$build/fuzz-run/$t"
  mkdir -p "$work/corpus" "$work/artifacts"
  for f in ${seeds[$t]}; do
    seed "$f" "$work/corpus/seed-$(echo "$f" | tr '/' '_')"
  done
  if [ -d "$regressions/$t" ]; then
    for f in "$regressions/$t"/*; do
      [ -f "$f" ] && head -c "$max_len" "$f" >"$work/corpus/regression-$(basename "$f")"
    done
  fi
  case $t in
    *yaml* | *camchain* | *config*) dict=fuzz/yaml.dict ;;
    *) dict=fuzz/csv.dict ;;
  esac
  echo "fuzz: $t for ${seconds} s ..."
  touch "$work/started"  # crashes of earlier runs stay in artifacts/ but are not counted
  rc=0
  "$build/bin/$t" "$work/corpus" -dict="$dict" -max_total_time="$seconds" -max_len="$max_len" \
    -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/artifacts/" \
    >"$work/log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$work/log" | tail -1)
  crashes=$(find "$work/artifacts" -type f -newer "$work/started" \
              \( -name 'crash-*' -o -name 'timeout-*' -o -name 'oom-*' -o -name 'leak-*' \) | wc -l)
  corpus=$(find "$work/corpus" -type f | wc -l)
  line=$(printf '%-24s %8s runs %6s exec/s  corpus %5s files  crashes %s' "$t" "${runs:-?}" \
         "${speed:-?}" "$corpus" "$crashes")
  if [ "$rc" -ne 0 ] || [ "$crashes" -ne 0 ]; then
    status=1
    line+="  (exit $rc; see $work/log and $work/artifacts/)"
  fi
  echo "$line"
  summary+=("$line")
done

echo
echo "fuzz summary (${seconds} s per target, max_len $max_len):"
printf '  %s\n' "${summary[@]}"
exit "$status"
