#!/usr/bin/env bash
# Cross-builds teleaid for the wrist-camera box (arm64) on a Debian 12 amd64 machine, runs the unit
# tests under qemu-user and writes the box's package, build/arm64/teleaid_<version>_arm64.deb.
#
#   scripts/build-arm64.sh [--tests all|quick|smoke|none] [--build-dir DIR]
#
#   --tests all    the whole unit suite under qemu-user (ctest; not the VM test, nor the three
#                  tests of EMULATOR_EXCLUDE below that qemu-user cannot run), default
#   --tests quick  the suite without its long end-to-end runs (QUICK_EXCLUDE below)
#   --tests smoke  teleaid alone (no test binary), then under qemu-user: evaluate on 40 synthetic
#                  scenes and 10 negatives (0 wrong, 0 false targets) and, where the eval-sample is
#                  given, detect on it scored by its own score.py; for CI, whose budget the quick
#                  suite's 11 min under qemu and the test binary's cross-build would break
#   --tests none   build and package only
#
# Everything comes from Debian's archive: the host's build and test tools (scripts/setup.sh), the
# cross toolchain (crossbuild-essential-arm64), the :arm64 development packages through multiarch
# (dpkg --add-architecture arm64) and qemu-user-static. As root it calls apt-get directly,
# otherwise through sudo. The toolchain file is cmake/toolchain-aarch64-linux-gnu.cmake.
set -euo pipefail
cd "$(dirname "$0")/.."

tests=all
build=build/arm64
while [ $# -gt 0 ]; do
  case "$1" in
    --tests) tests="${2:?--tests needs all, quick or none}"; shift 2 ;;
    --tests=*) tests="${1#--tests=}"; shift ;;
    --build-dir) build="${2:?--build-dir needs a directory}"; shift 2 ;;
    --build-dir=*) build="${1#--build-dir=}"; shift ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "build-arm64: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$tests" in all|quick|smoke|none) ;; *) echo "build-arm64: --tests takes all, quick, smoke or none, not '$tests'" >&2; exit 2 ;; esac

# Left out under qemu-user in every mode, because the emulator cannot give what they check:
# - V4l2SourceTest.ARegularFileOrANonVideoDeviceIsAClearError: qemu-user passes on only the
#   ioctls it translates; VIDIOC_QUERYCAP on /dev/null gets ENOSYS from qemu instead of the
#   kernel's ENOTTY, so the message cannot say "not a V4L2 device".
# - PipelineTest.SlowVisionShowsOnlyNewestFramesAndCountsTheSkipped: a camera clock of 2 ms that
#   the emulated capture thread itself cannot keep up with (137 of 150 frames lost at the source).
# - ServiceTest.AGoalSavedJustBeforeSigtermIsWritten: its button script asks for the goal at
#   start and the test stops the service once the command is logged, not once a frame has a pose;
#   under emulation no frame had been processed by then in one of two runs (0 shown), so there
#   was no pose to save. The race is the test's; it passes natively.
EMULATOR_EXCLUDE='V4l2SourceTest\.ARegularFileOrANonVideoDeviceIsAClearError|PipelineTest\.SlowVisionShowsOnlyNewestFramesAndCountsTheSkipped|ServiceTest\.AGoalSavedJustBeforeSigtermIsWritten'
# --tests quick also leaves out the long end-to-end runs, each 60–180 s under qemu-user on the
# 2-core CI machine (README "Building for the box"): the detector over the whole envelope, the
# tracker's rendered sequences, the calibration sweeps, evaluate, the 300-frame telemetry replay
# and the service's start-retry and reload waits. They run natively in every CI run.
QUICK_EXCLUDE='DetectorTest\.(RandomScenesAcrossTheEnvelopeAreFoundAndAccurate|IncompleteTargetsAndDecoysAreNeverFound)|TrackerTest\.(FollowsFastBlurredMotionWithoutReacquiring|LosesTheTargetLeavingTheImageAndReacquiresOnTheFirstWholeFrame|ProfileTrackingIsUsedOnSmoothMotionAndIsAsAccurateAsTheWindowSearch)|Calibration\.SyntheticViewsMeetTheIssuesAccuracy|GridDetection\.(NumbersEveryCircleCorrectlyInPartialViewsAndAmongDecoys|AViewWithoutTheGridIsRefused)|Cli\.EvaluateSmallRunMeetsTargets|TelemetryCli\.EveryFrameOfAReplayArrivesOnceInOrderWithTheLogsNumbers|ServiceTest\.(WhileRetryingTheStartSighupAndSigtermAreHandled|AReloadThatCannotStartKeepsTheRunningSessionAndTheNextReloadIsTaken)'

phase_start=$SECONDS
phase() {
  echo "build-arm64: $1 took $((SECONDS - phase_start)) s"
  phase_start=$SECONDS
}

# ---------------------------------------------------------------- packages
./scripts/setup.sh

# libc6:arm64 is also the loader and libc qemu-user runs the binaries with.
arm64_packages=(
  libc6
  libtomlplusplus-dev libpng-dev zlib1g-dev libspdlog-dev libv4l-dev libgpiod-dev libsystemd-dev
  libgtest-dev libboost-dev
)
host_packages=(crossbuild-essential-arm64 qemu-user-static)

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "build-arm64: need root or sudo to install packages" >&2; exit 1; }
  sudo=(sudo)
fi
export DEBIAN_FRONTEND=noninteractive

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

need_update=0
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  echo "build-arm64: adding the arm64 architecture to dpkg"
  "${sudo[@]}" dpkg --add-architecture arm64
  need_update=1
fi
missing=()
for p in "${host_packages[@]}"; do installed "$p" || missing+=("$p"); done
for p in "${arm64_packages[@]}"; do installed "$p:arm64" || missing+=("$p:arm64"); done
if [ ${#missing[@]} -gt 0 ]; then
  need_update=1
fi
if [ "$need_update" -eq 1 ]; then
  "${sudo[@]}" apt-get update -q
fi
if [ ${#missing[@]} -gt 0 ]; then
  # The archive's sources (one-line sources.list or deb822 .sources) carry arm64 unless an entry
  # limits itself to other architectures ("[arch=amd64]", "Architectures: amd64").
  if ! apt-cache show libc6:arm64 >/dev/null 2>&1; then
    echo "build-arm64: apt has no arm64 packages after 'apt-get update'. Entries limited to other" >&2
    echo "architectures (add arm64 to them, or drop the limit, for Debian's own archive):" >&2
    grep -rnE '^[[:space:]]*Architectures:|\[[^]]*arch=' /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null >&2 || true
    exit 1
  fi
  echo "build-arm64: installing ${missing[*]}"
  "${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
qemu="$(command -v qemu-aarch64-static)"
phase "packages"

# ---------------------------------------------------------------- cross-build
# The accuracy tests read the eval-sample where it is given (as scripts/test.sh does).
if [ -z "${TELEAID_SHARED_DIR:-}" ] && [ -d ../shared/eval-sample ]; then
  TELEAID_SHARED_DIR="$(cd ../shared && pwd)"
  export TELEAID_SHARED_DIR
fi
options=()
if command -v ccache >/dev/null; then
  options+=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
if [ -n "${TELEAID_SHARED_DIR:-}" ]; then
  options+=("-DTELEAID_SHARED_DIR=$TELEAID_SHARED_DIR")
fi
jobs="$(nproc)"
# smoke: no test binary at all (cpack's install step would otherwise build it too). The whole
# default target is built in every mode: the package also needs its generated man page and
# changelog (teleaid_package_docs), which a build of the teleaid target alone does not write.
build_tests=ON
[ "$tests" = smoke ] && build_tests=OFF
cmake -S . -B "$build" -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake \
  -DCMAKE_BUILD_TYPE=Release -DTELEAID_BUILD_TESTS=$build_tests -DTELEAID_BUILD_BENCH=OFF "${options[@]}"
cmake --build "$build" --parallel "$jobs"
file "$build/teleaid" | grep -q 'ARM aarch64' || { echo "build-arm64: $build/teleaid is not an aarch64 executable: $(file "$build/teleaid")" >&2; exit 1; }
"$qemu" "$build/teleaid" --version
phase "cross-build"

# ---------------------------------------------------------------- tests under qemu-user
# ctest runs each test as "qemu-aarch64-static teleaid_tests --gtest_filter=…"
# (CMAKE_CROSSCOMPILING_EMULATOR; the toolchain file says why without -L); the threaded tests
# run there too. The VM test (label vm) boots an amd64 kernel: not here.
case "$tests" in
  all) exclude="^($EMULATOR_EXCLUDE)\$" ;;
  quick) exclude="^($EMULATOR_EXCLUDE|$QUICK_EXCLUDE)\$" ;;
esac
if [ "$tests" = smoke ]; then
  # Exit status 3 is a wrong pose or a false target (teleaid evaluate --help). The per-frame
  # time budget is thread CPU time, and emulation is several times slower than the box: at the
  # shipped 8 ms a third of the scenes run out of time under qemu. The budget's maximum, 20 ms,
  # lets the smoke run measure the arm64 detector rather than the emulator.
  sed 's/^time_budget_ms = .*/time_budget_ms = 20.0/' firmware-config/teleaid.toml >"$build/smoke.toml"
  grep -q '^time_budget_ms = 20.0' "$build/smoke.toml" || { echo "build-arm64: no time_budget_ms in firmware-config/teleaid.toml" >&2; exit 1; }
  "$qemu" "$build/teleaid" evaluate --config "$build/smoke.toml" --count 40 --negatives 10 --seed 11 \
    | tee "$build/smoke-evaluate.json"
  if [ -n "${TELEAID_SHARED_DIR:-}" ] && [ -d "$TELEAID_SHARED_DIR/eval-sample" ]; then
    sample="$TELEAID_SHARED_DIR/eval-sample"
    "$qemu" "$build/teleaid" detect --config "$sample/config.toml" "$sample"/img_*.pgm >"$build/smoke-detect.jsonl"
    /usr/bin/python3 "$sample/score.py" "$sample" "$build/smoke-detect.jsonl" >"$build/smoke-score.txt"
    sed -n 1,12p "$build/smoke-score.txt"
  fi
elif [ "$tests" != none ]; then
  ctest --test-dir "$build" --output-on-failure --parallel "$jobs" --timeout 900 --label-exclude vm \
    --exclude-regex "$exclude"
else
  echo "build-arm64: tests not run (--tests none)"
fi
phase "tests ($tests)"

# ---------------------------------------------------------------- the package
(cd "$build" && cpack -G DEB --config CPackConfig.cmake)
version="$(sed -n 's/^project(teleaid VERSION \([0-9.]*\) .*/\1/p' CMakeLists.txt)"
deb="$build/teleaid_${version}_arm64.deb"
[ -f "$deb" ] || { echo "build-arm64: cpack did not write $deb" >&2; exit 1; }
arch="$(dpkg-deb -f "$deb" Architecture)"
[ "$arch" = arm64 ] || { echo "build-arm64: $deb says Architecture: $arch" >&2; exit 1; }
packaged="$(dpkg-deb --fsys-tarfile "$deb" | tar -xO ./usr/bin/teleaid | file -)"
echo "build-arm64: /usr/bin/teleaid in the package: ${packaged#*: }"
case "$packaged" in *"ARM aarch64"*) ;; *) echo "build-arm64: the packaged teleaid is not aarch64" >&2; exit 1 ;; esac
lintian --fail-on error,warning "$deb"
phase "package"
echo "build-arm64: wrote $deb (Architecture: $arch)"
