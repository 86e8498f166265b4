#!/usr/bin/env bash
# The test command: installs what is missing, builds with AddressSanitizer and UBSan, and runs
# the whole GoogleTest suite under ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
build=build/asan
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTELEAID_SANITIZE=ON -DTELEAID_BUILD_BENCH=OFF
cmake --build "$build" --parallel "$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$build" --output-on-failure --parallel "$(nproc)" --timeout 900
