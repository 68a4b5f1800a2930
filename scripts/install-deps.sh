#!/usr/bin/env bash
# Installs every build and test dependency of lfsim from Debian 12 packages.
# Run as root on a fresh Debian 12 machine. Safe to rerun.
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
pkgs=(
  # gnuplot draws every plot: lfsim report's, verify's and lfsim bench
  # lightfield's (without it: the numbers only, and a warning)
  gnuplot-nox
  # headless Chromium: the test that opens lfsim report's page in a browser
  # (tests/report; it skips without it)
  chromium
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libtbb-dev
  libopencv-dev libopencv-contrib-dev
  libceres-dev
  libapriltag-dev
  libembree-dev
  libopenimageio-dev
  libflann-dev liblz4-dev zlib1g-dev
  # libdeflate: the PNG compression of calibrate's overlay images and the inflation of dataset PNGs
  libdeflate-dev
  # Highway: SIMD vector types and run-time dispatch (SSE4 / AVX2 / AVX-512) for
  # the light-field renderer's kernels and the path tracer's batched shading
  libhwy-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  # the Python module (python/, docs/python.md) and its tests; OpenCV's Python
  # module runs docs/python.md's solvePnP example in the tests
  pybind11-dev python3-dev python3-numpy python3-pytest python3-opencv
  nlohmann-json3-dev libpugixml-dev libcli11-dev libyaml-cpp-dev
  # Debian 12's Imath and OpenImageIO CMake configs reference the Imath Python
  # bindings and the OpenImageIO tools; without them find_package(OpenImageIO) fails.
  python3-imath openimageio-tools
  # clang and libFuzzer build the fuzz harnesses (scripts/fuzz.sh, -DLFSIM_FUZZ=ON);
  # the normal build and its tests need neither
  clang libfuzzer-14-dev
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
