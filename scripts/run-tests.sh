#!/usr/bin/env bash
# Fresh Debian 12 machine, as root: installs the dependencies, builds, runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
ctest --test-dir build --output-on-failure -j 2
