#!/usr/bin/env bash
# `pip install .` into a fresh virtual environment, used from outside the source tree as a user
# would: the package (module, stubs, py.typed), signatures inspect reads, frames tracked from
# numpy, and the commands it installs (artrack, artrack-batch, artrack-report).
#   tests/python/venv_install.sh [SOURCE_DIR]
# Run by .ci/run after the test suite (not a CTest test: it builds the project once more and
# fetches scikit-build-core for pip's isolated build). The environment takes Debian's numpy,
# matplotlib and Dask (--system-site-packages); CMake builds against the libraries
# scripts/setup.sh installs. The build folder build/pip is kept: a second run only relinks
# (and pip keeps no wheel of its own: each run installs what the sources are now).
set -euo pipefail
src=$(cd "${1:-$(dirname "$0")/../..}" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
venv=$work/venv
/usr/bin/python3 -m venv --system-site-packages "$venv"
if command -v ccache > /dev/null && [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ]; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
fi
export CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-2}
echo "venv_install: pip install $src (build folder $src/build/pip)"
if ! "$venv/bin/pip" install --quiet --disable-pip-version-check --no-cache-dir \
     --config-settings=build-dir="$src/build/pip" "$src" > "$work/pip.log" 2>&1; then
  cat "$work/pip.log"
  exit 1
fi

cd "$work"  # nowhere near the sources: the installed package is the one imported
export SAMPLE=$src/data/sample VENV=$venv
"$venv/bin/python" - <<'EOF'
import inspect, os
import cv2, numpy as np
import artrack

venv, sample = os.environ["VENV"], os.environ["SAMPLE"]
package = os.path.dirname(artrack.__file__)
assert package.startswith(venv), package
for f in ("__init__.pyi", "py.typed", "_tools/batch.py", "_tools/report.py"):
    assert os.path.isfile(os.path.join(package, f)), f
# The bundled data in the environment's share/artrack, found from the module's own place.
assert artrack._artrack._data_dir == os.path.join(venv, "share/artrack"), artrack._artrack._data_dir
assert os.path.isfile(os.path.join(venv, "share/artrack/sample/sample.mp4"))
assert str(inspect.signature(artrack.solve)) == \
    "(object, image, camera=None, method='auto', **options)"
assert "tag_size" in inspect.signature(artrack.Detector.detect).parameters
cap = cv2.VideoCapture(os.path.join(sample, "sample.mp4"))
tracker = artrack.Tracker(os.path.join(sample, "calib.yml"), os.path.join(sample, "scene.json"))
rows = []
for _ in range(10):
    ok, frame = cap.read()
    rows += tracker.track(frame)
assert [r.status for r in rows] == ["ok"] * 10, rows
tags = artrack.Detector().detect(frame, camera=tracker.camera.K, tag_size=0.05)
assert sorted(t.id for t in tags) == [0, 1, 2, 3] and all(t.pose.ok for t in tags)
print(f"venv_install: artrack {artrack.__version__} from {package}: ok")
EOF

for tool in artrack artrack-batch artrack-report; do
  [ -x "$venv/bin/$tool" ] || { echo "venv_install: $venv/bin/$tool missing"; exit 1; }
done
"$venv/bin/artrack" --version
# `overlay` with no input: the sample installed in the environment, not the source tree's.
"$venv/bin/artrack" overlay --no-progress --no-video --frames 0:5 --out-dir sample > sample.log 2>&1 ||
  { cat sample.log; exit 1; }
video=$("$venv/bin/python" -c "import json; print(json.load(open('sample/timing.json'))['input']['video'])")
[ "$video" = "$venv/share/artrack/sample/sample.mp4" ] ||
  { echo "venv_install: the CLI's sample was read from $video"; exit 1; }
echo "venv_install: artrack overlay with no input read $video"
# The installed commands on a real run: a one-entry batch (it finds the artrack installed
# beside it) and the charts of its timing report.
printf '{"id": "clip", "video": "%s", "calib": "%s", "scene": "%s", "options": ["--frames", "0:5"]}\n' \
  "$SAMPLE/sample.mp4" "$SAMPLE/calib.yml" "$SAMPLE/scene.json" > manifest.jsonl
"$venv/bin/artrack-batch" manifest.jsonl --out-dir batch --workers 1 --no-chart > batch.log 2>&1 ||
  { cat batch.log; exit 1; }
[ -f batch/clip/poses.csv ] && [ -f batch/batch_summary.json ] || { cat batch.log; exit 1; }
"$venv/bin/artrack-report" batch/clip/timing.json --out-dir charts > report.log 2>&1 ||
  { cat report.log; exit 1; }
[ -f charts/stages.png ] && [ -f charts/summary.txt ] || { cat report.log; exit 1; }
echo "venv_install: artrack-batch and artrack-report: ok"
