#!/usr/bin/env bash
# The layering test checked itself: on a copy of the sources it passes, and each include that
# runs back up a layer or sideways, put into one file of the copy, makes it fail naming that
# file. A layering test that cannot fail proves nothing.
#   layering_selftest.sh SOURCE_DIR
set -uo pipefail
src=$(cd "${1:?source dir}" && pwd)
test=$src/tests/scripts/layering_test.sh
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -r "$src/core" "$src/detect" "$src/render" "$src/app" "$work/"
if ! out=$(bash "$test" "$work" 2>&1); then
  echo "layering_selftest: the clean copy fails:"
  echo "$out"
  exit 1
fi
status=0
# FILE|INCLUDE: one bad arrow each.
while IFS='|' read -r file include; do
  cp "$work/$file" "$work/$file.orig"
  echo "#include $include" >> "$work/$file"
  out=$(bash "$test" "$work" 2>&1)
  code=$?
  if [ $code = 0 ] || ! grep -q "$file:" <<< "$out"; then
    echo "layering_selftest: $file with #include $include: exit $code, and the file is not named:"
    echo "$out"
    status=1
  else
    echo "layering_selftest: caught $file -> $include"
  fi
  mv "$work/$file.orig" "$work/$file"
done <<'CASES'
app/pipeline/overlay.cpp|"commands/solve_command.hpp"
app/pipeline/reports.hpp|<CLI/CLI.hpp>
app/pipeline/scene.cpp|"bindings.hpp"
app/python/module.cpp|"commands/overlay_command.hpp"
app/python/frames.cpp|<CLI/CLI.hpp>
app/commands/synth_command.cpp|"commands/solve_command.hpp"
app/commands/regress_command.hpp|"commands/overlay_command.hpp"
app/track/src/pose_stage.cpp|"pipeline/scene.hpp"
app/track/include/artrack/track/tracking.hpp|"artrack/render/renderer.hpp"
render/src/renderer.cpp|"artrack/detect/targets.hpp"
detect/src/targets.cpp|"artrack/track/tracking.hpp"
core/src/solve.cpp|<opencv2/core.hpp>
core/include/artrack/core/pose.hpp|"artrack/detect/targets.hpp"
CASES
[ $status = 0 ] && echo "layering_selftest: ok"
exit $status
