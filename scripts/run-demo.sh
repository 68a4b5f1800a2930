#!/usr/bin/env bash
# Fresh Debian 12 machine, as root: installs the dependencies, builds, runs `lfsim demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
./build/apps/lfsim/lfsim demo -o out/demo
