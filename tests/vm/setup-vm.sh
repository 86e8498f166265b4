#!/usr/bin/env bash
# Prepares what the VM test boots, from Debian bookworm packages only, and caches it under CACHE_DIR:
#   - the host tools: qemu-system-x86, busybox-static, v4l-utils, kmod, cpio (apt-get install, as root);
#   - Debian's kernel image, unpacked with dpkg -x (the host's own kernel is left untouched);
#   - gpio-sim, built out of tree against the matching linux-headers from linux-source-6.1
#     (Debian's kernel does not ship it), with irq_sim.c compiled into the same module.
# Idempotent: a second run with everything in place installs and builds nothing.
# Usage: setup-vm.sh CACHE_DIR        Writes CACHE_DIR/vm.env (ABI, KERNEL = the ELF vmlinux, MODROOT,
# GPIO_SIM_KO).
# Exit status 77: the packages cannot be had here (not root and none installed, no archive).
set -euo pipefail

cache=${1:?usage: setup-vm.sh CACHE_DIR}
mkdir -p "$cache"
cache=$(cd "$cache" && pwd)
log() { echo "setup-vm: $*" >&2; }
t0=$(date +%s)

export DEBIAN_FRONTEND=noninteractive
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
apt_updated=0
apt_install() {
  local missing=() p
  for p in "$@"; do installed "$p" || missing+=("$p"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    log "need root to install: ${missing[*]}"
    return 77
  fi
  if [ $apt_updated -eq 0 ]; then apt-get update -q >&2 || true; apt_updated=1; fi
  log "installing ${missing[*]}"
  apt-get install -y -q --no-install-recommends "${missing[@]}" >&2
}

# The kernel ABI comes from the metapackage, so image, headers and source agree.
abi=""
if [ -f "$cache/abi" ]; then abi=$(cat "$cache/abi"); fi
if [ -z "$abi" ]; then
  abi=$(apt-cache depends linux-headers-amd64 2>/dev/null | sed -n 's/.*Depends: linux-headers-\(.*-amd64\)$/\1/p' | head -1)
  if [ -z "$abi" ]; then
    apt-get update -q >&2 || true; apt_updated=1
    abi=$(apt-cache depends linux-headers-amd64 2>/dev/null | sed -n 's/.*Depends: linux-headers-\(.*-amd64\)$/\1/p' | head -1)
  fi
  [ -n "$abi" ] || { log "cannot find the kernel ABI (linux-headers-amd64 unknown to apt)"; exit 77; }
  echo "$abi" >"$cache/abi"
fi
kver=$(apt-cache policy "linux-headers-$abi" | sed -n 's/^ *Candidate: //p')
[ "$kver" != "(none)" ] && [ -n "$kver" ] || kver=""
log "kernel $abi ${kver:+($kver)}"

# Host tools and the build inputs of gpio-sim. linux-source-6.1 is pinned to the headers' version
# where the archive still has it.
source_pkg=linux-source-6.1
if [ -n "$kver" ] && apt-cache madison linux-source-6.1 | grep -q " $kver "; then source_pkg="linux-source-6.1=$kver"; fi
status=0
apt_install qemu-system-x86 busybox-static v4l-utils kmod cpio xz-utils gpiod build-essential python3 python3-numpy \
  "linux-headers-$abi" || status=$?
if [ $status -eq 0 ] && ! installed linux-source-6.1; then apt_install "$source_pkg" || status=$?; fi
[ $status -eq 0 ] || exit $status
t1=$(date +%s)

# The kernel image, unpacked (never installed).
kroot="$cache/kernel-$abi"
if [ ! -f "$kroot/.done" ]; then
  rm -rf "$kroot" && mkdir -p "$kroot"
  ( cd "$kroot" && apt-get download -q -o APT::Sandbox::User=root "linux-image-$abi" >&2 )
  dpkg -x "$kroot"/linux-image-"$abi"_*.deb "$kroot/root"
  rm -f "$kroot"/linux-image-"$abi"_*.deb
  depmod -b "$kroot/root" "$abi"
  # The uncompressed ELF kernel boots through its PVH entry (qemu -kernel): without KVM, the
  # bzImage's own xz decompression under emulation costs tens of seconds per boot.
  /usr/bin/python3 - "$kroot/root/boot/vmlinuz-$abi" "$kroot/vmlinux" <<'PY'
import lzma, sys
data = open(sys.argv[1], "rb").read()
start = data.find(b"\xfd7zXZ\x00")
if start < 0:
    sys.exit("no xz stream in " + sys.argv[1])
elf = lzma.LZMADecompressor().decompress(data[start:])
if elf[:4] != b"\x7fELF":
    sys.exit("the xz stream in " + sys.argv[1] + " is not an ELF kernel")
open(sys.argv[2], "wb").write(elf)
PY
  touch "$kroot/.done"
fi
t2=$(date +%s)

# gpio-sim out of tree: gpio-sim.c + gpiolib.h + irq_sim.c in one module. irq_to_desc() is not
# exported in 6.1, so irq_sim's handle_simple_irq(irq_to_desc(n)) becomes generic_handle_irq(n).
gdir="$cache/gpio-sim-$abi"
if [ ! -f "$gdir/gpio-sim.ko" ]; then
  rm -rf "$gdir" && mkdir -p "$gdir"
  tarball=$(ls /usr/src/linux-source-6.1.tar.* 2>/dev/null | head -1)
  [ -n "$tarball" ] || { log "linux-source-6.1 installed but no /usr/src/linux-source-6.1.tar.*"; exit 1; }
  tar -xf "$tarball" -C "$gdir" --strip-components=1 \
    linux-source-6.1/drivers/gpio/gpio-sim.c linux-source-6.1/drivers/gpio/gpiolib.h \
    linux-source-6.1/kernel/irq/irq_sim.c
  mv "$gdir/drivers/gpio/gpio-sim.c" "$gdir/gpio-sim-main.c"
  mv "$gdir/drivers/gpio/gpiolib.h" "$gdir/gpiolib.h"
  sed 's/handle_simple_irq(irq_to_desc(irqnum))/generic_handle_irq(irqnum)/' "$gdir/kernel/irq/irq_sim.c" >"$gdir/irq_sim.c"
  grep -q 'generic_handle_irq(irqnum)' "$gdir/irq_sim.c" || { log "irq_sim.c patch did not apply"; exit 1; }
  rm -rf "$gdir/drivers" "$gdir/kernel"
  printf 'obj-m := gpio-sim.o\ngpio-sim-y := gpio-sim-main.o irq_sim.o\n' >"$gdir/Kbuild"
  nice -n 10 make -s -C "/usr/src/linux-headers-$abi" M="$gdir" modules >&2
  [ -f "$gdir/gpio-sim.ko" ] || { log "gpio-sim.ko was not built"; exit 1; }
fi
t3=$(date +%s)

kernel="$kroot/vmlinux"
[ -f "$kernel" ] || { log "no $kernel (unpacked from the image package)"; exit 1; }
cat >"$cache/vm.env" <<ENV
ABI=$abi
KERNEL=$kernel
MODROOT=$kroot/root
GPIO_SIM_KO=$gdir/gpio-sim.ko
ENV
log "ready: packages $((t1 - t0)) s, kernel unpack $((t2 - t1)) s, gpio-sim build $((t3 - t2)) s"
