#!/usr/bin/env bash
# Installs the Debian bookworm packages teleaid builds, tests and runs with. Idempotent and
# non-interactive; as root it calls apt-get directly, otherwise through sudo.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config file dpkg-dev
  libeigen3-dev libtomlplusplus-dev libpng-dev zlib1g-dev libspdlog-dev
  libv4l-dev libgpiod-dev gpiod libsystemd-dev systemd
  console-setup-linux
  googletest libgtest-dev libbenchmark-dev libapriltag-dev
  clang libclang-rt-14-dev  # scripts/fuzz.sh: libFuzzer and its sanitizer runtimes
  python3 python3-numpy
  lintian libboost-math-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -q
"${sudo[@]}" apt-get install -y -q --no-install-recommends "${missing[@]}"
