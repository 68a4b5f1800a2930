#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/; clang, AddressSanitizer + UBSan) in
# build-fuzz and runs each in turn for a given time, then prints per harness
# the executions, executions per second and findings (docs/testing.md, "Fuzzing").
#
#   scripts/fuzz.sh [SECONDS_PER_HARNESS] [HARNESS...]     default: 60 s, every harness
#
# Each harness starts from its regression corpus fuzz/corpus/<harness>/ (read
# only) and keeps what it learns in build-fuzz/corpus/<harness>/. A finding
# (crash, sanitizer report, uncaught exception, timeout above 10 s, more than
# 2 GB) stops that harness; its input is saved under build-fuzz/findings/<harness>/
# and its log in build-fuzz/logs/<harness>.log. Once fixed, copy the input into
# fuzz/corpus/<harness>/ so that ctest's fuzz_<harness> re-checks it.
# Environment: LFSIM_FUZZ_JOBS (build jobs, default 2), LFSIM_FUZZ_NICE
# (niceness of the runs, default 10), LFSIM_FUZZ_ARGS (extra libFuzzer flags),
# LFSIM_FUZZ_NO_BUILD=1 (run what build-fuzz already holds).
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
[ $# -gt 0 ] && shift
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -eq 0 ]; then
  echo "usage: scripts/fuzz.sh [SECONDS_PER_HARNESS] [HARNESS...]" >&2
  exit 2
fi
all=()
for f in fuzz/fuzz_*.cpp; do
  n=$(basename "$f" .cpp)
  all+=("${n#fuzz_}")
done
harnesses=("$@")
[ ${#harnesses[@]} -eq 0 ] && harnesses=("${all[@]}")
for h in "${harnesses[@]}"; do
  if [ ! -f "fuzz/fuzz_$h.cpp" ]; then
    echo "unknown harness '$h' (known: ${all[*]})" >&2
    exit 2
  fi
done

if [ -z "${LFSIM_FUZZ_NO_BUILD:-}" ]; then
  launcher=()
  command -v ccache >/dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DLFSIM_FUZZ=ON "${launcher[@]}" >/dev/null
  targets=()
  for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
  ninja -C build-fuzz -j "${LFSIM_FUZZ_JOBS:-2}" "${targets[@]}"
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/fuzz/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p build-fuzz/logs
summary=()
total_findings=0
for h in "${harnesses[@]}"; do
  mkdir -p "build-fuzz/corpus/$h" "build-fuzz/findings/$h"
  log="build-fuzz/logs/$h.log"
  before=$(find "build-fuzz/findings/$h" -type f | wc -l)
  echo "== $h: ${seconds} s (log $log)"
  set +e
  # shellcheck disable=SC2086
  nice -n "${LFSIM_FUZZ_NICE:-10}" "build-fuzz/fuzz/fuzz_$h" "build-fuzz/corpus/$h" "fuzz/corpus/$h" \
    -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
    -artifact_prefix="build-fuzz/findings/$h/" ${LFSIM_FUZZ_ARGS:-} >"$log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  found=$(( $(find "build-fuzz/findings/$h" -type f \( -name 'crash-*' -o -name 'leak-*' -o -name 'timeout-*' -o -name 'oom-*' \) | wc -l) - before ))
  [ "$rc" -ne 0 ] && [ "$found" -eq 0 ] && found=1  # a failure that left no input (see the log)
  total_findings=$((total_findings + found))
  line=$(printf '%-18s %12s execs %8s exec/s %6s MB peak  %d finding(s)' "$h" "${execs:-?}" "${rate:-?}" "${rss:-?}" "$found")
  if [ "$found" -gt 0 ]; then
    line+="  -> $(grep -m1 -E '^==[0-9]+==ERROR|^SUMMARY|runtime error|uncaught exception|terminate called|ERROR: libFuzzer' "$log" | cut -c1-160)"
  fi
  echo "$line"
  summary+=("$line")
done
echo
echo "harness                   executions     exec/s      peak    findings"
printf '%s\n' "${summary[@]}"
[ "$total_findings" -eq 0 ]
