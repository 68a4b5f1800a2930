#!/usr/bin/env bash
# Sanitizer builds of the test suite (docs/testing.md, section "Sanitizers").
#
#   scripts/sanitize.sh [address|thread] [ctest args...]
#
# address (default): AddressSanitizer + UndefinedBehaviorSanitizer (leaks too) in
#   build-asan, over every test executable. Tests labelled `slow` are left out:
#   they take minutes in Release and would take hours here (LFSIM_SAN_SLOW=1
#   keeps them).
# thread: ThreadSanitizer in build-tsan, over the tests of the renderer, `simulate`
#   and `calibrate`: the suites of test_render, test_sim and test_calib.
#
# Extra arguments go to ctest after the defaults, e.g.
#   scripts/sanitize.sh address -R '^Camera'
# Environment:
#   LFSIM_SAN_EXES      test executables to build and run, by module
#                       (default: all for address, "render sim calib" for thread)
#   LFSIM_SAN_BINARY=0  do not build the lfsim binary (tests that run it then fail)
#   LFSIM_SAN_JOBS      build and ctest jobs (default 2)
#   LFSIM_SAN_NO_BUILD=1  skip configure and build
#   LFSIM_SAN_SLOW=1    run the tests labelled slow as well
# The first finding stops its process (halt_on_error); the script fails if any
# sanitizer report was written, whatever ctest said.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
mode=${1:-address}
[[ $# -gt 0 ]] && shift
jobs=${LFSIM_SAN_JOBS:-2}
supp=$root/scripts/sanitizers
all_exes="core formats scenes render sim calib lightfield"

case $mode in
  address)
    dir=build-asan
    flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
    exes=${LFSIM_SAN_EXES:-$all_exes}
    ;;
  thread)
    dir=build-tsan
    flags="-fsanitize=thread -fno-omit-frame-pointer"
    exes=${LFSIM_SAN_EXES:-"render sim calib"}
    ;;
  *) echo "usage: $0 [address|thread] [ctest args...]" >&2; exit 2 ;;
esac
# Sanitized -O1 code makes GCC 12 report std::regex's and std::function's
# members as maybe uninitialized inside libstdc++, which the precompiled
# headers no longer mark as a system header (CMakeLists.txt).
flags="$flags -Wno-maybe-uninitialized"

if [[ ${LFSIM_SAN_NO_BUILD:-0} != 1 ]]; then
  launcher=()
  if command -v ccache >/dev/null; then
    launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
    # What ccache needs to cache compiles that use a precompiled header.
    export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
  fi
  # -O1 -g: readable stacks at a bearable speed. Tests are discovered at ctest time
  # (PRE_TEST), so the build never runs a sanitized executable. The test
  # executables do not pull in the lfsim binary: it is a target of its own here.
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -DNDEBUG" \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="$flags" -DCMAKE_SHARED_LINKER_FLAGS="$flags" \
    -DCMAKE_GTEST_DISCOVER_TESTS_DISCOVERY_MODE=PRE_TEST \
    -DLFSIM_TESTS_NEED_BINARY=OFF -DLFSIM_BUILD_BENCH=OFF "${launcher[@]}" >/dev/null
  targets=()
  [[ ${LFSIM_SAN_BINARY:-1} != 0 ]] && targets+=(lfsim)
  for e in $exes; do targets+=("test_$e"); done
  cmake --build "$dir" -j "$jobs" --target "${targets[@]}"
fi

# Reports go to files, one per process, not to stderr: many tests run the lfsim
# binary and check its stderr and exit code, and a report there could pass for an
# expected failure. exitcode=86 marks a sanitizer's abort.
logs=$root/$dir/sanitizer-logs/$(date +%Y%m%d-%H%M%S)-$$
mkdir -p "$logs"
common="halt_on_error=1:exitcode=86:log_path=$logs/report:log_exe_name=1"
export ASAN_OPTIONS="$common:detect_leaks=1:check_initialization_order=1:strict_init_order=1:suppressions=$supp/asan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="$common:print_stacktrace=1:suppressions=$supp/ubsan.supp"
export TSAN_OPTIONS="$common:second_deadlock_stack=1:suppressions=$supp/tsan.supp"

# Sanitized code runs 2-20x slower; the tests keep their 900 s limit (TIMEOUT).
ctest_args=(--test-dir "$dir" --output-on-failure -j "$jobs")
[[ ${LFSIM_SAN_SLOW:-0} == 1 ]] || ctest_args+=(-LE slow)
if [[ $exes != "$all_exes" ]]; then
  # ctest names tests Suite.Name: select the suites of the chosen executables (a
  # suite of the same name in another executable comes along).
  suites=$(for e in $exes; do
      "$dir/tests/test_$e" --gtest_list_tests; done |
    sed -n 's/^\([A-Za-z0-9_/]*\)\..*/\1/p' | sort -u | paste -sd '|')
  ctest_args+=(-R "^($suites)\\.")
fi
rc=0
ctest "${ctest_args[@]}" "$@" || rc=$?
shopt -s nullglob
reports=("$logs"/report*)
if (( ${#reports[@]} > 0 )); then
  for r in "${reports[@]}"; do echo "=== $r"; cat "$r"; done
  echo "sanitize.sh: ${#reports[@]} sanitizer report(s) in $logs" >&2
  exit 1
fi
echo "sanitize.sh: no sanitizer report ($logs)"
exit "$rc"
