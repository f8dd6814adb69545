#!/usr/bin/env bash
# Installs the Debian 12 packages artrack builds and tests with. Idempotent; run as root or
# with sudo available.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
packages=(
  cmake ninja-build g++ pkg-config
  libeigen3-dev            # core/
  nlohmann-json3-dev libcli11-dev   # app/
  libgtest-dev libgmock-dev         # tests/
  libopencv-dev            # detect/ (video, chessboard), render/ (images), tests/bench peers
  libapriltag-dev          # detect/: AprilTag 3
  libosmesa6-dev libgl-dev # render/: offscreen OpenGL (llvmpipe)
  libglm-dev               # render/: the GL-side matrices
  python3-matplotlib python3-numpy  # scripts/report.py (run with /usr/bin/python3)
  chromium                 # tests/python/test_report.py: the HTML report drawn headless
  visp-images-data         # ViSP's mbt/cube recording (GPL-2, read in place, not copied)
  libvisp-mbt-dev          # tests/bench/cube_bench: ViSP's own tracker as the peer
  libvisp-blob-dev libvisp-vision-dev  # tests/bench/mire2_bench: vpDot2 + vpPose as the peer
  python3-opencv           # scripts/compare_cube.py
  opencv-doc               # tests/bench/object_bench: OpenCV's sample photos as backgrounds
  pybind11-dev python3-dev python3-pytest   # app/python (the Python module) and its tests
  python3-venv             # tests/python/venv_install.sh: `pip install .` in a fresh venv
  python3-mypy             # tests/python/test_api.py: the stubs checked by mypy's stubtest
  python3-distributed      # scripts/batch.py (Dask distributed)
  clang libfuzzer-14-dev libclang-rt-14-dev   # scripts/fuzz.sh (libFuzzer harnesses)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  echo "setup: all packages present" >&2
fi
