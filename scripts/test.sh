#!/usr/bin/env bash
# The test command: installs what is missing, builds with AddressSanitizer and UBSan and runs the
# whole suite under ctest (unit tests, CLI tests, the VM test of the device paths); then builds
# with ThreadSanitizer and runs the threaded pipeline's tests under it.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
jobs="$(nproc)"
# Frames from an independent renderer, with truth (eval-sample/), are handed to the project in a
# folder beside the clone on the development machines and in CI; the accuracy tests use them
# where they are given (TELEAID_SHARED_DIR), and skip, saying so, where not.
if [ -z "${TELEAID_SHARED_DIR:-}" ] && [ -d ../shared/eval-sample ]; then
  TELEAID_SHARED_DIR="$(cd ../shared && pwd)"
  export TELEAID_SHARED_DIR
fi

build=build/asan
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTELEAID_SANITIZE=ON -DTELEAID_BUILD_BENCH=OFF
cmake --build "$build" --parallel "$jobs"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir "$build" --output-on-failure --parallel "$jobs" --timeout 900 --label-exclude vm

# Every file reader under libFuzzer (clang, ASan+UBSan): the whole corpus with issue 16's
# regression inputs, then 20 s of fuzzing per target.
FUZZ_SECONDS="${FUZZ_SECONDS:-20}" ./scripts/fuzz.sh

# The device paths on a real kernel (tests/vm): qemu runs the optimised build, whose timings the
# VM test's waits were measured with (under emulation an ASan binary is several times slower).
# Then vm_systemd: that build's .deb (cpack, which also needs the man page and changelog) under
# systemd as PID 1 on a debootstrapped bookworm root. Verbose: each VM step and its timings are
# in the output whether it passes or not.
release=build/vm-release
cmake -S . -B "$release" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTELEAID_BUILD_TESTS=ON -DTELEAID_BUILD_BENCH=OFF
cmake --build "$release" --parallel "$jobs" --target teleaid teleaid_package_docs
ctest --test-dir "$release" --verbose --timeout 900 --label-regex vm --no-tests=error

tsan=build/tsan
cmake -S . -B "$tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTELEAID_TSAN=ON -DTELEAID_BUILD_BENCH=OFF
cmake --build "$tsan" --parallel "$jobs" --target teleaid_tests
# TSan needs a fixed address layout on kernels with high mmap randomisation (setarch -R).
TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 setarch "$(uname -m)" -R \
  "$tsan/teleaid_tests" --gtest_filter='SpscRing*:Pipeline*:Capture*:Synthetic*:Y4mSource*:Input*:Scripted*:TrialRecorder*:FrameMeter*:SceneCapture*:SyntheticScene*'
