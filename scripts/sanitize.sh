#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer with leak detection:
# configures (once) and builds build-asan/ (RelWithDebInfo, -fsanitize=address,undefined,
# UB fatal), then runs CTest there. The Python module is not built here (an ASan library
# cannot be loaded into a plain interpreter); the installed-package test is skipped (it links
# a consumer without the sanitizers). Leaks inside Mesa's OSMesa are suppressed
# (tests/sanitizers/lsan.supp), nothing else.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build-asan/build.ninja ]; then
  # -O1 -g1: a third of RelWithDebInfo's compile time, line numbers in every report.
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
        -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DARTRACK_SANITIZE=ON \
        -DARTRACK_BUILD_PYTHON=OFF -DARTRACK_BUILD_BENCHMARKS=OFF
fi
cmake --build build-asan -j2
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizers/lsan.supp:print_suppressions=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-asan --output-on-failure -j2 -E 'installed_package_consumer' "$@"
