#!/usr/bin/env bash
# Installs the build into a fresh prefix and uses it as a user would: a CMake project with
# find_package(artrack), a plain compiler line with pkg-config, the Python package and the CLI.
#   tests/consumer/run.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
echo "installed into $prefix: $(find "$prefix" -type f | wc -l) files"

cmake -S "$src/tests/consumer" -B "$work/cmake" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_PREFIX_PATH="$prefix" > "$work/configure.log"
cmake --build "$work/cmake" > "$work/build.log" || { cat "$work/build.log"; exit 1; }
"$work/cmake/consumer"

export PKG_CONFIG_PATH=$(dirname "$(find "$prefix" -name artrack.pc)")
echo "pkg-config: artrack $(pkg-config --modversion artrack)"
# OpenCV 4.6's headers warn in C++20 (enum arithmetic) when they are not system includes.
# shellcheck disable=SC2046
c++ -std=c++20 -Wno-deprecated-enum-enum-conversion "$src/tests/consumer/main.cpp" \
    -o "$work/pc_consumer" \
    $(pkg-config --cflags --libs artrack)
"$work/pc_consumer"

site=$(dirname "$(find "$prefix" -path '*dist-packages/artrack/__init__.py')")
PYTHONPATH=$(dirname "$site") /usr/bin/python3 -c "
import artrack, numpy as np
assert artrack.__file__.startswith('$prefix'), artrack.__file__
cam = artrack.Camera(800, 800, 320, 240)
cube = np.array([[x, y, z] for x in (0, .1) for y in (0, .1) for z in (0, .1)])
r = artrack.solve(cube, cam.project(cube + [0, 0, 0.6]), camera=cam)
assert r.ok and abs(r.t[2] - 0.6) < 1e-9, r
print('python: installed artrack', artrack.__version__, 'ok')"
"$prefix/bin/artrack" --version
