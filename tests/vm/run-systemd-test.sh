#!/usr/bin/env bash
# teleaid's .deb under a real systemd as PID 1 (issue 13): boots Debian bookworm's kernel under
# qemu on a debootstrapped bookworm root whose /sbin/init is systemd, and there, as a unit of its
# own, tests/vm/systemd-steps.sh installs the package with dpkg -i and drives teleaid.service:
# Type=notify start, reload, a watchdog restart, an upgrade to a newer build, stop.
# Exit status: 0 pass, 1 fail, 77 skip (not root, qemu cannot run, the archive is unreachable).
#
# Usage: run-systemd-test.sh BUILD_DIR|TELEAID.deb WORK_DIR
#   BUILD_DIR: a configured and built teleaid build directory; the .deb is made there with cpack.
#   WORK_DIR/cache: the kernel (setup-vm.sh, shared with run-vm-test.sh) and the bookworm root,
#   kept across runs (keyed on its package list). WORK_DIR/systemd: this run.
#   Environment: VM_TIMEOUT (s, default 600), VM_MEMORY (MiB, default 1024), VM_CPUS (default 2
#   where the host has 2 cores), VM_KEEP=1 keeps the images after a pass, TELEAID_VM_ROOT_CACHE
#   (another directory for the bookworm root, e.g. one kept across build directories).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
input=${1:?usage: run-systemd-test.sh BUILD_DIR|TELEAID.deb WORK_DIR}
work=${2:?usage: run-systemd-test.sh BUILD_DIR|TELEAID.deb WORK_DIR}
mkdir -p "$work"
work=$(cd "$work" && pwd)
cache="$work/cache"
root_cache=${TELEAID_VM_ROOT_CACHE:-$cache}
run="$work/systemd"
timeout_s=${VM_TIMEOUT:-600}
memory=${VM_MEMORY:-1024}
t_start=$(date +%s)
say() { echo "systemd-test: $*"; }
skip() {
  echo "SKIP: $*"
  exit 77
}
die() {
  echo "FAIL: $*"
  exit 1
}
elapsed() { echo $(($(date +%s) - $1)); }

[ "$(id -u)" -eq 0 ] || skip "not root: debootstrap and the root's file ownership need root"
rm -rf "$run" && mkdir -p "$run/payload"

# ---- the packages under test ----------------------------------------------------------------------
t0=$(date +%s)
if [ -d "$input" ]; then
  command -v cpack >/dev/null || die "no cpack to make the .deb in $input"
  (cd "$input" && cpack -G DEB --config CPackConfig.cmake -B "$run/cpack" >"$run/cpack.log" 2>&1) ||
    die "cpack failed in $input: $(tail -5 "$run/cpack.log")"
  deb=$(ls "$run"/cpack/teleaid_*.deb | head -1)
else
  deb=$input
fi
[ -f "$deb" ] || die "no .deb at $deb"
old_version=$(dpkg-deb -f "$deb" Version)
# The newer build: the same package repacked with a higher Version. The version is CMake's
# project(VERSION) with no cache variable to raise it, and a second full build costs ~8 min on two
# cores; what an upgrade exercises (dpkg's conffile handling, the maintainer scripts, a replaced
# /usr/bin/teleaid that the restarted service must run) is the same for any higher version.
new_version="$old_version+upgrade1"
dpkg-deb -R "$deb" "$run/repack"
sed -i "s/^Version: .*/Version: $new_version/" "$run/repack/DEBIAN/control"
dpkg-deb --root-owner-group -b "$run/repack" "$run/payload/new.deb" >/dev/null
rm -rf "$run/repack"
cp "$deb" "$run/payload/old.deb"
dpkg --compare-versions "$new_version" gt "$old_version" || die "$new_version is not newer than $old_version"
say "packages: $(basename "$deb") ($old_version) and its repack $new_version"
t_deb=$(elapsed $t0)

# ---- kernel (setup-vm.sh, cached) and qemu ----------------------------------------------------------
t0=$(date +%s)
status=0
"$here/setup-vm.sh" "$cache" || status=$?
[ $status -eq 77 ] && skip "the VM's packages cannot be installed here (see setup-vm messages above)"
[ $status -eq 0 ] || die "setup-vm.sh failed ($status)"
# shellcheck source=/dev/null
. "$cache/vm.env"
command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 is not installed"
qemu-system-x86_64 -version >/dev/null 2>&1 || skip "qemu-system-x86_64 does not start here"
export DEBIAN_FRONTEND=noninteractive
for tool in debootstrap:debootstrap mkfs.ext4:e2fsprogs; do
  command -v "${tool%%:*}" >/dev/null || apt-get install -y -q --no-install-recommends "${tool#*:}" >/dev/null ||
    die "cannot install ${tool#*:}"
done
t_setup=$(elapsed $t0)

# ---- the bookworm root (debootstrap, cached) --------------------------------------------------------
# systemd as /sbin/init (systemd-sysv), udev (the package's postinst calls udevadm where udev
# runs), and the .deb's Depends, so that dpkg -i in the VM, which has no network, finds them all
# installed (dpkg checks every one of them and their versions).
deps=$(dpkg-deb -f "$deb" Depends | tr ',' '\n' | sed 's/|.*//; s/(.*)//; s/[[:space:]]//g' | sed '/^$/d')
# debootstrap installs real packages only: a virtual one (libspdlog1.10-fmt9, provided by
# libspdlog1.10) becomes its provider, as this machine's apt knows it.
real_deps=()
# apt-cache needs the package lists (a fresh machine may have none yet).
if ! apt-cache policy systemd 2>/dev/null | grep -q 'Candidate: [0-9]'; then apt-get update -q >/dev/null 2>&1 || true; fi
for p in $deps; do
  cand=$(apt-cache policy "$p" 2>/dev/null | sed -n 's/^ *Candidate: //p')
  if [ -n "$cand" ] && [ "$cand" != "(none)" ]; then
    real_deps+=("$p")
  else
    provider=$(apt-cache showpkg "$p" 2>/dev/null | sed -n '/^Reverse Provides:/,$p' | sed -n '2s/ .*//p')
    [ -n "$provider" ] || die "the package's dependency $p is neither a package nor provided by one here"
    real_deps+=("$provider")
  fi
done
packages=$(printf '%s\n' systemd systemd-sysv udev "${real_deps[@]}" | sort -u | tr '\n' ',' | sed 's/,$//')
# The mirror the machine's own apt uses, as scripts/check-fresh-root.sh finds it.
mirror=$( (sed -n 's/^deb \(http[^ ]*\) bookworm main.*/\1/p' /etc/apt/sources.list 2>/dev/null || true) | head -1)
if [ -z "$mirror" ] && [ -f /etc/apt/sources.list.d/debian.sources ]; then
  mirror=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/debian.sources | grep -v security | head -1)
fi
# Bump root_format when the preparation below changes what the cached root holds.
root_format=1
root_key=$(echo "bookworm minbase $packages format $root_format" | sha1sum | cut -c1-12)
root="$root_cache/bookworm-systemd-$root_key"
t0=$(date +%s)
debootstrapped=0
if [ ! -f "$root/.done" ]; then
  [ -n "$mirror" ] || skip "no bookworm archive in this machine's apt sources"
  /usr/lib/apt/apt-helper download-file "$mirror/dists/bookworm/Release" "$run/Release" >/dev/null 2>&1 ||
    skip "the Debian archive ($mirror) is unreachable from here: no root to boot"
  rm -rf "$root" && mkdir -p "$root_cache"
  say "debootstrap --variant=minbase bookworm ($mirror) with: $packages"
  nice -n 10 debootstrap --variant=minbase --include="$packages" bookworm "$root" "$mirror" >"$run/debootstrap.log" 2>&1 ||
    die "debootstrap failed: $(tail -5 "$run/debootstrap.log")"
  # Not needed in the VM: the downloaded .debs and the package lists (dpkg's own database stays).
  rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/* "$root"/usr/share/locale/*
  echo teleaid-vm >"$root/etc/hostname"
  printf '127.0.0.1 localhost\n127.0.1.1 teleaid-vm\n' >"$root/etc/hosts"
  # A machine ID now: an empty one makes the first boot a "first boot" (presets, firstboot).
  tr -d '-' </proc/sys/kernel/random/uuid >"$root/etc/machine-id"
  # The root is mounted read-write by the initramfs; nothing else to mount.
  : >"$root/etc/fstab"
  # Nothing logs in, and no timer runs during the test.
  for unit in getty@tty1.service serial-getty@ttyS0.service apt-daily.timer apt-daily-upgrade.timer \
    e2scrub_all.timer fstrim.timer dpkg-db-backup.timer; do
    ln -sf /dev/null "$root/etc/systemd/system/$unit"
  done
  touch "$root/.done"
  debootstrapped=1
fi
t_root=$(elapsed $t0)
[ $debootstrapped -eq 1 ] && say "bookworm root made in $t_root s: $(du -sh "$root" | cut -f1)"

# ---- the VM's disks: root (cached root + this run's payload) and an empty results disk ------------
t0=$(date +%s)
img_root="$run/root"
cp -a "$root" "$img_root"
rm -f "$img_root/.done"
mkdir -p "$img_root/root/teleaid-test"
cp "$run/payload/old.deb" "$run/payload/new.deb" "$img_root/root/teleaid-test/"
install -m 0755 "$here/systemd-steps.sh" "$img_root/root/teleaid-test/systemd-steps.sh"
printf 'OLD_VERSION=%q\nNEW_VERSION=%q\n' "$old_version" "$new_version" >"$img_root/root/teleaid-test/params"
# The test driver: a unit started once the boot reached multi-user.target.
cat >"$img_root/etc/systemd/system/teleaid-systemd-test.service" <<'EOF'
[Unit]
Description=teleaid systemd test driver (tests/vm/systemd-steps.sh)
After=multi-user.target

[Service]
Type=exec
ExecStart=/root/teleaid-test/systemd-steps.sh /root/teleaid-test

[Install]
WantedBy=multi-user.target
EOF
mkdir -p "$img_root/etc/systemd/system/multi-user.target.wants"
ln -sf ../teleaid-systemd-test.service "$img_root/etc/systemd/system/multi-user.target.wants/teleaid-systemd-test.service"
# Room for the package, the journal and the screen file beside what the root holds.
size_mb=$(($(du -sm "$img_root" | cut -f1) + 384))
mkfs.ext4 -q -F -L teleaid-root -d "$img_root" "$run/root.img" "${size_mb}M"
rm -rf "$img_root"
truncate -s 64M "$run/out.img"

# The initramfs: busybox and the modules that reach the root disk, in kmod's load order.
modlist="$run/modules.list"
: >"$modlist"
for m in virtio_pci virtio_blk ext4; do
  modprobe -d "$MODROOT" -S "$ABI" --show-depends "$m" | while read -r kind path _; do
    [ "$kind" = insmod ] || continue
    name=$(basename "$path" .ko)
    rel=${path#"$MODROOT"}
    grep -q "^$name " "$modlist" || echo "$name $rel" >>"$modlist"
  done
done
grep -q '^ext4 ' "$modlist" && grep -q '^virtio_blk ' "$modlist" || die "ext4 or virtio_blk missing from $MODROOT"
ird="$run/initramfs"
mkdir -p "$ird"/{bin,sbin,proc,sys,dev,tmp,newroot}
cp /bin/busybox "$ird/bin/busybox"
while read -r _ rel; do mkdir -p "$ird$(dirname "$rel")" && cp "$MODROOT$rel" "$ird$rel"; done <"$modlist"
cp "$modlist" "$ird/modules.list"
install -m 0755 "$here/systemd-initramfs-init.sh" "$ird/init"
(cd "$ird" && find . | cpio -o -H newc --quiet) >"$run/initramfs.cpio"
rm -rf "$ird"
t_image=$(elapsed $t0)
say "images made in $t_image s: root $(du -h --apparent-size "$run/root.img" | cut -f1) (ext4), initramfs $(du -h "$run/initramfs.cpio" | cut -f1)"

# ---- boot ----------------------------------------------------------------------------------------------
accel=(-accel tcg -cpu max)
if [ -r /dev/kvm ] && [ -w /dev/kvm ]; then accel=(-accel kvm -cpu host); fi
cpus=${VM_CPUS:-$(($(nproc) >= 2 ? 2 : 1))}
console="$run/console.log" steps="$run/steps.log"
say "booting $ABI (${accel[1]}, $cpus CPUs) with systemd as PID 1; console: $console"
t0=$(date +%s)
qemu_status=0
# ttyS0: the kernel's and systemd's console; ttyS1: the driver's step lines only.
nice -n 10 timeout "$timeout_s" qemu-system-x86_64 -nodefaults -no-reboot "${accel[@]}" -m "$memory" -smp "$cpus" \
  -display none -monitor none -serial "file:$console" -serial "file:$steps" \
  -kernel "$KERNEL" -initrd "$run/initramfs.cpio" \
  -append "console=ttyS0 panic=-1 loglevel=4 rdinit=/init systemd.show_status=auto" \
  -drive "file=$run/root.img,format=raw,if=virtio" -drive "file=$run/out.img,format=raw,if=virtio" \
  -nic none >"$run/qemu.log" 2>&1 || qemu_status=$?
t_vm=$(elapsed $t0)
if [ ! -s "$console" ]; then
  cat "$run/qemu.log"
  skip "qemu exited ($qemu_status) before the kernel printed anything: qemu cannot run here"
fi
[ $qemu_status -eq 124 ] && say "the VM did not power off within $timeout_s s"
mkdir -p "$run/out"
tar -xf "$run/out.img" -C "$run/out" 2>/dev/null || say "no results on the VM's results disk"

# ---- judge: every step once, and PASS ------------------------------------------------------------------
# The serial line ends lines with CR LF.
touch "$steps"
tr -d '\r' <"$steps" >"$steps.tmp" && mv "$steps.tmp" "$steps"
sed 's/^/  /' "$steps"
verdict=0
for name in boot install notify_waits configure start watchdog_fed reload watchdog upgrade_restart \
  upgrade_conffile upgrade_enablement stop; do
  n=$(grep -c "^step $name " "$steps" || true)
  if [ "$n" -ne 1 ] || ! grep -q "^step $name PASS " "$steps"; then
    say "step $name: not passed ($n lines)"
    verdict=1
  fi
done
grep -q '^done failures=0' "$steps" || verdict=1
grep -q '^step .* FAIL' "$steps" && verdict=1
[ $qemu_status -eq 0 ] || verdict=1
# When the VM booted and ran, where the steps spent the time (the guest's own uptime stamps).
t_boot=$(sed -n 's/^step boot .*\[t=\([0-9.]*\) s\]$/\1/p' "$steps")
say "timings: packages ${t_deb} s, setup-vm ${t_setup} s, root $t_root s$([ $debootstrapped -eq 1 ] && echo ' (debootstrap)' || echo ' (cached)'), images ${t_image} s, VM ${t_vm} s (boot to the driver ${t_boot:-?} s), whole test $(elapsed "$t_start") s"
if [ $verdict -ne 0 ]; then
  echo "FAIL: the systemd test failed; console: $console, steps: $steps, journal and details: $run/out"
  exit 1
fi
echo "PASS: teleaid.service under systemd as PID 1: every step passed"
[ "${VM_KEEP:-0}" = 1 ] || rm -f "$run/root.img" "$run/out.img" "$run/initramfs.cpio"
exit 0
