#!/usr/bin/env bash
# The layering, checked on the sources: no include runs back up a layer or sideways
# (docs/DESIGN.md). CMake enforces the same with the libraries' links (artrack_pipeline does not
# link artrack_commands; the Python module links the pipeline only); this names the file.
#   core/           Eigen and the standard library only
#   detect/         core
#   render/         core (never detect/ or track/)
#   app/track/      core, detect (no pipeline, commands, render, files of the CLI)
#   app/pipeline/   core, detect, render, track (never commands/ or the Python module)
#   app/python/     the pipeline and below (never commands/: the bindings do not sit on the CLI)
#   app/commands/   anything below it; a command's file never another command's header (what
#                   two commands share belongs in the pipeline); main.cpp dispatches to all
# Usage: layering_test.sh SOURCE_DIR (tests/scripts/layering_selftest.sh checks that it fails
# on a bad include)
set -uo pipefail
root=${1:?source dir}
cd "$root" || exit 2
status=0
check() {  # check FOLDER PATTERN-OF-FORBIDDEN-INCLUDES WHY
  local hits
  hits=$(grep -rnE "^#include [<\"]($2)" --include='*.hpp' --include='*.cpp' "$1" || true)
  if [ -n "$hits" ]; then
    echo "layering: $1 must not include $3:"
    echo "$hits"
    status=1
  fi
}
check core 'opencv2/|GL/|EGL/|glm/|apriltag|nlohmann/|pybind11/|artrack/(detect|render|track)/|pipeline/|commands/' \
  "OpenCV, GL, GLM, files' libraries or any other artrack layer"
check detect 'GL/|EGL/|glm/|pybind11/|artrack/(render|track)/|pipeline/|commands/' "render, track or app"
check render 'artrack/(detect|track)/|apriltag|pybind11/|pipeline/|commands/' "detect, track or app"
check app/track 'GL/|EGL/|artrack/render/|pipeline/|commands/|nlohmann/|CLI/|pybind11/' \
  "render, the pipeline, the commands, the CLI's file libraries or the Python module"
check app/pipeline 'commands/|CLI/|pybind11/|bindings\.hpp' "the commands or the Python module"
check app/python 'commands/|CLI/' "the commands (the bindings use the pipeline, as the CLI does)"
for f in app/commands/*_command.cpp app/commands/*_command.hpp; do
  [ -e "$f" ] || continue
  own=$(basename "${f%.*}")
  hits=$(grep -nE '^#include [<"]commands/' "$f" | grep -v "commands/$own\.hpp" || true)
  if [ -n "$hits" ]; then
    echo "layering: $f must not include another command's header:"
    echo "$hits" | sed "s|^|$f:|"
    status=1
  fi
done
[ $status = 0 ] && echo "layering: ok"
exit $status
