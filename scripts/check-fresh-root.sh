#!/usr/bin/env bash
# Checks the README's set-up the way a new user meets it: debootstraps a minimal Debian bookworm
# root, copies this checkout into it, runs scripts/setup.sh there as root and checks that every
# program the build, the tests and the VM test call is then present and that CMake configures.
# A development machine has many packages a fresh one lacks (issue 13: `file`, dpkg-shlibdeps),
# so a green CI here proves nothing about a clean box; this does.
#
# Usage (as root; uses the Debian archive this machine's apt is set up with):  scripts/check-fresh-root.sh [--build] [ROOT_DIR]
#   --build   also builds everything and runs the packaging and CLI tests inside the root (slow)
set -euo pipefail
cd "$(dirname "$0")/.."
build=0
if [ "${1:-}" = "--build" ]; then build=1; shift; fi
root=${1:-/var/tmp/teleaid-fresh-root}
[ "$(id -u)" -eq 0 ] || { echo "check-fresh-root: run as root (debootstrap and chroot)" >&2; exit 1; }
command -v debootstrap >/dev/null || { apt-get update -q; apt-get install -y -q --no-install-recommends debootstrap; }
mirror=$( (sed -n 's/^deb \(http[^ ]*\) bookworm main.*/\1/p' /etc/apt/sources.list 2>/dev/null || true) | head -1)
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list.d/debian.sources ]; then
  mirror=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/debian.sources | grep -v security | head -1)
fi
[ -n "$mirror" ] || { echo "check-fresh-root: no bookworm archive found in this machine's apt sources" >&2; exit 1; }
if [ ! -x "$root/usr/bin/apt-get" ]; then
  rm -rf "$root"
  echo "check-fresh-root: debootstrap --variant=minbase bookworm $root ($mirror)"
  debootstrap --variant=minbase bookworm "$root" "$mirror" >/dev/null
fi
rm -rf "$root/src/teleaid"
mkdir -p "$root/src"
git ls-files -z | tar --null -T - -cf - | (mkdir -p "$root/src/teleaid" && tar -xf - -C "$root/src/teleaid")
mount_done=()
cleanup() { for m in "${mount_done[@]}"; do umount -l "$m" 2>/dev/null || true; done; }
trap cleanup EXIT
for m in proc sys dev; do mount --bind "/$m" "$root/$m"; mount_done+=("$root/$m"); done
cp /etc/resolv.conf "$root/etc/resolv.conf" 2>/dev/null || true
# The programs the build, the tests (tests/*.cpp call some with popen) and the VM test use.
tools="cmake ninja c++ pkg-config file dpkg dpkg-deb dpkg-shlibdeps cpack ctest python3 setarch systemd-analyze gpiomon"
chroot "$root" /usr/bin/env -i PATH=/usr/sbin:/usr/bin:/sbin:/bin HOME=/root bash -euo pipefail -c "
  cd /src/teleaid
  ./scripts/setup.sh
  missing=''
  for t in $tools; do command -v \$t >/dev/null || missing=\"\$missing \$t\"; done
  [ -z \"\$missing\" ] || { echo \"check-fresh-root: missing after setup.sh:\$missing\" >&2; exit 1; }
  /usr/bin/python3 -c 'import numpy' || { echo 'check-fresh-root: python3-numpy missing' >&2; exit 1; }
  cmake -S . -B build/fresh -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  if [ $build -eq 1 ]; then
    cmake --build build/fresh --parallel \$(nproc)
    ctest --test-dir build/fresh --output-on-failure -R 'DebianPackage|Cli\\.'
  fi
"
echo "check-fresh-root: PASS: setup.sh installs every program the build and the tests call ($tools), CMake configures"
