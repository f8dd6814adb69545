#!/usr/bin/env bash
# libFuzzer on artrack's input readers: the solve JSON reader and solvers, the scene reader, the
# calibration reader and the regress manifest reader (tests/fuzz), built with clang into
# build-fuzz/ with AddressSanitizer + UBSan.
#   scripts/fuzz.sh                 # CI: a fixed number of runs per harness, fixed seed
#   scripts/fuzz.sh --seconds 600   # longer: each harness for that long, random seed
# Seeds: tests/fuzz/corpus/<harness>/ (never written); what a run finds new goes to
# build-fuzz/corpus/<harness>/, crashes to build-fuzz/crashes/ (then: build-fuzz/tests/fuzz/fuzz_X FILE).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=(-runs=${FUZZ_RUNS:-50000} -seed=1)
if [ "${1:-}" = "--seconds" ]; then mode=(-max_total_time="$2"); fi
if [ ! -f build-fuzz/build.ninja ]; then
  CXX=clang++ CC=clang cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DARTRACK_FUZZ=ON -DARTRACK_BUILD_PYTHON=OFF -DARTRACK_BUILD_BENCHMARKS=OFF
fi
cmake --build build-fuzz -j2 --target fuzz_solve fuzz_scene fuzz_calibration fuzz_manifest fuzz_model
export ASAN_OPTIONS=detect_leaks=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0
rm -rf build-fuzz/crashes
mkdir -p build-fuzz/crashes
for h in solve scene calibration manifest model; do
  mkdir -p "build-fuzz/corpus/$h"
  echo "fuzz: $h (${mode[*]})"
  rc=0
  build-fuzz/tests/fuzz/fuzz_$h "${mode[@]}" -max_len=4096 -timeout=10 -rss_limit_mb=2048 \
      -artifact_prefix=build-fuzz/crashes/$h- -print_final_stats=1 \
      "build-fuzz/corpus/$h" "tests/fuzz/corpus/$h" > "build-fuzz/fuzz_$h.log" 2>&1 || rc=$?
  tail -n 8 "build-fuzz/fuzz_$h.log"
  if [ "$rc" != 0 ]; then
    grep -m 3 -E "ERROR|SUMMARY|runtime error" "build-fuzz/fuzz_$h.log" || true
    echo "fuzz: $h failed (exit $rc): $(ls build-fuzz/crashes/ 2>/dev/null | tr '\n' ' ')"
    exit 1
  fi
done
echo "fuzz: every harness ran without a crash, leak, hang or undefined behaviour"
