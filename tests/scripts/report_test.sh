#!/usr/bin/env bash
# scripts/report.py on a real timing report: one run, then two runs compared; and a clear
# error for a file that is not a timing report.
set -euo pipefail
artrack="$1"; source_dir="$2"; work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
"$artrack" overlay --no-progress --frames 0:20 --timing a.json --out a.mp4 --poses a.csv
"$artrack" overlay --no-progress --frames 0:20 --sequential --timing b.json --out b.mp4 --poses b.csv
"$source_dir/scripts/report.py" a.json --out-dir one > one.txt
for f in stages.png latency.png budget.png summary.txt; do test -s "one/$f" || { echo "missing one/$f"; exit 1; }; done
grep -q "frames: 20" one.txt
grep -q "^detect " one.txt
"$source_dir/scripts/report.py" a.json b.json --out-dir two > two.txt
for f in A_stages.png B_stages.png compare.png summary.txt; do test -s "two/$f" || { echo "missing two/$f"; exit 1; }; done
grep -q "^fps " two.txt
echo '{"not": "a report"}' > bad.json
if "$source_dir/scripts/report.py" bad.json --out-dir bad 2> err.txt; then echo "bad input accepted"; exit 1; fi
grep -q "bad.json: frames: missing" err.txt
echo "report_test: ok"
