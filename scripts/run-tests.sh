#!/usr/bin/env bash
# Fresh Debian 12 machine, as root: installs the dependencies, builds, runs the
# test suite without the tests labelled `slow` (suites named *Slow, minutes
# each); LFSIM_TEST_SLOW=1 runs those too (docs/testing.md). Further arguments
# go to ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
label=(-LE slow)
if [[ "${LFSIM_TEST_SLOW:-0}" == 1 ]]; then
  label=()
fi
ctest --test-dir build --output-on-failure -j 2 "${label[@]}" "$@"
