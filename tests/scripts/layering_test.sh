#!/usr/bin/env bash
# The layering, checked on the sources: no include runs back up a layer (docs/DESIGN.md).
#   core/           Eigen and the standard library only
#   detect/         core
#   render/         core (never detect/ or track/)
#   app/track/      core, detect (no pipeline, commands, render, files of the CLI)
#   app/pipeline/   core, detect, render, track (never commands/)
#   app/commands/   anything below it
# Usage: layering_test.sh SOURCE_DIR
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
check core 'opencv2/|GL/|EGL/|glm/|apriltag|nlohmann/|artrack/(detect|render|track)/|pipeline/|commands/' \
  "OpenCV, GL, GLM, files' libraries or any other artrack layer"
check detect 'GL/|EGL/|glm/|artrack/(render|track)/|pipeline/|commands/' "render, track or app"
check render 'artrack/(detect|track)/|apriltag|pipeline/|commands/' "detect, track or app"
check app/track 'GL/|EGL/|artrack/render/|pipeline/|commands/|nlohmann/|CLI/' \
  "render, the pipeline, the commands or the CLI's file libraries"
check app/pipeline 'commands/|CLI/' "the commands"
[ $status = 0 ] && echo "layering: ok"
exit $status
