#!/usr/bin/env bash
# Installs the build into a fresh prefix and uses it as a user would: a CMake project with
# find_package(artrack) (the whole package; COMPONENTS core alone, with nothing but Eigen to
# be found; an unknown component), a plain compiler line with pkg-config, the Python package and
# the CLI; then moves the prefix elsewhere and runs the CLI and Python there on the bundled
# sample, which must be read from the moved prefix.
#   tests/consumer/run.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
echo "installed into $prefix: $(find "$prefix" -type f | wc -l) files"

configure() {  # configure BUILD_FOLDER PREFIX [CMAKE ARGS...]
  local dir=$1 at=$2
  shift 2
  cmake -S "$src/tests/consumer" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_PREFIX_PATH="$at" "$@" > "$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log"; return 1; }
  cmake --build "$dir" > "$dir.build.log" 2>&1 || { cat "$dir.build.log"; return 1; }
}

configure "$work/cmake" "$prefix"
"$work/cmake/consumer"

# COMPONENTS core: the packages the other components need are made unfindable, so that asking
# for any of them fails the configuration; and the link line names none of their libraries.
configure "$work/core" "$prefix" -DARTRACK_COMPONENTS=core \
          -DCMAKE_DISABLE_FIND_PACKAGE_OpenCV=ON -DCMAKE_DISABLE_FIND_PACKAGE_apriltag=ON \
          -DCMAKE_DISABLE_FIND_PACKAGE_OpenGL=ON -DCMAKE_DISABLE_FIND_PACKAGE_glm=ON \
          -DCMAKE_DISABLE_FIND_PACKAGE_Threads=ON
link=$(ninja -C "$work/core" -t commands core_consumer | tail -n 1)
if grep -qiE 'opencv|apriltag|libGL|EGL|OSMesa|artrack_(detect|render|track)' <<< "$link"; then
  echo "core-only consumer: its link line names another component's libraries:"
  echo "$link"
  exit 1
fi
"$work/core/core_consumer"
echo "core-only consumer: configured with OpenCV, apriltag, OpenGL, GLM and Threads unfindable"

# An unknown component: a configuration error that names it and the components there are.
if cmake -S "$src/tests/consumer" -B "$work/unknown" -G Ninja -DCMAKE_PREFIX_PATH="$prefix" \
         "-DARTRACK_COMPONENTS=core;trak" > "$work/unknown.log" 2>&1; then
  echo "find_package(artrack COMPONENTS core trak) succeeded"
  exit 1
fi
# (CMake wraps the message: compared with its lines joined.)
tr -s ' \n' '  ' < "$work/unknown.log" |
  grep -q 'artrack has no component "trak" (its components: core, detect, render, track)' ||
  { cat "$work/unknown.log"; exit 1; }
echo "find_package(artrack COMPONENTS core trak): refused, naming the component"

export PKG_CONFIG_PATH=$(dirname "$(find "$prefix" -name artrack.pc)")
echo "pkg-config: artrack $(pkg-config --modversion artrack)"
# OpenCV 4.6's headers warn in C++20 (enum arithmetic) when they are not system includes.
# shellcheck disable=SC2046
c++ -std=c++20 -Wno-deprecated-enum-enum-conversion "$src/tests/consumer/main.cpp" \
    -o "$work/pc_consumer" \
    $(pkg-config --cflags --libs artrack)
"$work/pc_consumer"

python_check() {  # python_check PREFIX: the package installed there, reading its own data
  local at=$1 site
  site=$(dirname "$(find "$at" -path '*dist-packages/artrack/__init__.py')")
  PYTHONPATH=$(dirname "$site") AT=$at /usr/bin/python3 -c "
import os, artrack, numpy as np
at = os.environ['AT']
assert artrack.__file__.startswith(at), artrack.__file__
assert artrack._artrack._data_dir == os.path.join(at, 'share/artrack'), artrack._artrack._data_dir
cam = artrack.Camera(800, 800, 320, 240)
cube = np.array([[x, y, z] for x in (0, .1) for y in (0, .1) for z in (0, .1)])
r = artrack.solve(cube, cam.project(cube + [0, 0, 0.6]), camera=cam)
assert r.ok and abs(r.t[2] - 0.6) < 1e-9, r
run = artrack.overlay(out='py/overlay.mp4', frames='0:5')
video = run.timing['input']['video']
assert video == os.path.join(at, 'share/artrack/sample/sample.mp4'), video
print('python: installed artrack', artrack.__version__, 'ok, the sample from', video)"
}
mkdir -p "$work/run"
cd "$work/run"  # nowhere near the sources
python_check "$prefix"
"$prefix/bin/artrack" --version

# Relocated: the prefix moved elsewhere, the source tree still in place. The CLI's bundled
# sample (`overlay` with no input) and regress's golden frames come from the moved prefix.
moved=$work/elsewhere/artrack
mkdir -p "$(dirname "$moved")"
mv "$prefix" "$moved"
"$moved/bin/artrack" overlay --no-progress --out-dir sample > overlay.log 2>&1 ||
  { cat overlay.log; exit 1; }
video=$(/usr/bin/python3 -c "import json; print(json.load(open('sample/timing.json'))['input']['video'])")
if [ "$video" != "$moved/share/artrack/sample/sample.mp4" ]; then
  echo "relocated: the sample was read from $video, not from $moved"
  exit 1
fi
rows=$(($(wc -l < sample/poses.csv) - 1))
[ "$rows" = 300 ] || { echo "relocated: $rows pose rows, expected 300"; exit 1; }
"$moved/bin/artrack" regress --out-dir regress > regress.log 2>&1 || { cat regress.log; exit 1; }
echo "relocated to $moved: overlay read the sample there ($rows rows), regress passed"
python_check "$moved"
configure "$work/core_moved" "$moved" -DARTRACK_COMPONENTS=core
"$work/core_moved/core_consumer"
