#!/usr/bin/env bash
# teleaid on a real Linux kernel: boots Debian bookworm's kernel under qemu with a busybox initramfs
# holding vivid, vfb, an out-of-tree gpio-sim and the teleaid binary, runs tests/vm/vm-init.sh as
# PID 1 (which drives the real V4L2, fbdev and GPIO paths) and judges what it wrote with
# check-vm.py. Exit status: 0 pass, 1 fail, 77 skip (qemu cannot run here at all).
# Usage: run-vm-test.sh TELEAID_BINARY WORK_DIR
#   Environment: VM_TIMEOUT (s, default 600), VM_MEMORY (MiB, default 1024), VM_CPUS (default 2 where
#   the host has 2 cores, else 1), VM_KEEP=1 keeps WORK_DIR/run even on success.
set -uo pipefail

here=$(cd "$(dirname "$0")" && pwd)
teleaid=${1:?usage: run-vm-test.sh TELEAID_BINARY WORK_DIR}
work=${2:?usage: run-vm-test.sh TELEAID_BINARY WORK_DIR}
mkdir -p "$work"
work=$(cd "$work" && pwd)
teleaid=$(cd "$(dirname "$teleaid")" && pwd)/$(basename "$teleaid")
cache="$work/cache"
run="$work/run"
timeout_s=${VM_TIMEOUT:-600}
memory=${VM_MEMORY:-1024}
t_start=$(date +%s)
say() { echo "vm-test: $*"; }
skip() { echo "SKIP: $*"; exit 77; }
die() { echo "FAIL: $*"; exit 1; }
elapsed() { echo $(($(date +%s) - $1)); }

[ -x "$teleaid" ] || die "no teleaid binary at $teleaid"

# ---- packages, kernel, gpio-sim (cached) ---------------------------------------------------------
t0=$(date +%s)
"$here/setup-vm.sh" "$cache"
status=$?
[ $status -eq 77 ] && skip "the VM's packages cannot be installed here (see setup-vm messages above)"
[ $status -eq 0 ] || die "setup-vm.sh failed ($status)"
t_setup=$(elapsed $t0)
# shellcheck source=/dev/null
. "$cache/vm.env"
command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 is not installed"
qemu-system-x86_64 -version >/dev/null 2>&1 || skip "qemu-system-x86_64 does not start here"

rm -rf "$run" && mkdir -p "$run"

# ---- base initramfs: busybox, the device tools, the modules (cached per kernel) ------------------
# Modules in load order, dependencies first, as kmod resolves them against the unpacked image.
# gpio-sim's lines are named as the config's [[buttons.button]] lines, in that order.
button_lines=$(sed -n 's/^line *= *"\(.*\)".*/\1/p' "$here/teleaid-vm.toml" | tr '\n' ' ')
[ -n "$button_lines" ] || die "no button lines in teleaid-vm.toml"
modlist="$run/modules.list"
: >"$modlist"
for m in configfs vivid vfb virtio_pci virtio_blk; do
  modprobe -d "$MODROOT" -S "$ABI" --show-depends "$m" | while read -r kind path _; do
    [ "$kind" = insmod ] || continue
    name=$(basename "$path" .ko); name=${name//-/_}
    rel=${path#"$MODROOT"}
    grep -q "^$name " "$modlist" || echo "$name $rel" >>"$modlist"
  done
done
echo "gpio_sim /lib/modules/$ABI/extra/gpio-sim.ko" >>"$modlist"
grep -q '^vivid ' "$modlist" && grep -q '^vfb ' "$modlist" || die "vivid or vfb missing from $MODROOT"

copy_elf() {  # copy_elf BINARY ROOT: the binary and every library ldd names, at the same paths
  local bin=$1 root=$2 lib
  mkdir -p "$root$(dirname "$bin")" && cp -L "$bin" "$root$bin"
  for lib in $(ldd "$bin" 2>/dev/null | sed -n 's/.*=> \(\/[^ ]*\).*/\1/p; s/^\s*\(\/[^ ]*\) (0x.*/\1/p'); do
    [ -e "$root$lib" ] || { mkdir -p "$root$(dirname "$lib")" && cp -L "$lib" "$root$lib"; }
  done
}

base_key=$(cat "$modlist" "$GPIO_SIM_KO" "$0" | sha1sum | cut -c1-12)
base="$cache/base-$base_key.cpio"
if [ ! -f "$base" ]; then
  t0=$(date +%s)
  root="$cache/base-root"
  rm -rf "$root" && mkdir -p "$root"/{bin,sbin,usr/bin,usr/sbin,proc,sys,dev,tmp,run,out,config,vm,etc}
  cp /bin/busybox "$root/bin/busybox"
  for tool in v4l2-ctl gpioinfo gpioget gpioset gpiomon gpiodetect chrt; do
    copy_elf "$(command -v "$tool")" "$root" || die "cannot copy $tool"
  done
  while read -r name rel; do
    if [ "$name" = gpio_sim ]; then src=$GPIO_SIM_KO; else src=$MODROOT$rel; fi
    mkdir -p "$root$(dirname "$rel")" && cp "$src" "$root$rel"
  done <"$modlist"
  (cd "$root" && find . | cpio -o -H newc --quiet) >"$base.tmp" && mv "$base.tmp" "$base"
  rm -rf "$root"
  say "base initramfs built in $(elapsed $t0) s: $(du -h "$base" | cut -f1)"
fi

# ---- frames at known poses, rendered by teleaid itself ------------------------------------------
config="$here/teleaid-vm.toml"
have_run=0 run_log_args=""
if "$teleaid" run --help >"$run/run-help.txt" 2>&1; then
  have_run=1
  # The per-frame log the pose checks read.
  if grep -q -- "--log" "$run/run-help.txt"; then run_log_args="--log /out/run.jsonl"
  else say "NOTE: teleaid run has no --log: the per-frame pose checks will fail"; fi
fi
# Until `teleaid run` exists the binary may predate the VM config's keys: the device checks then
# render and detect with the firmware config (same camera and target); with run, the VM config must load.
detect_config=$config
if ! err=$("$teleaid" render --config "$config" --pose 0,0,400,0,0,0 --out "$run/probe.pgm" 2>&1 >/dev/null); then
  [ $have_run -eq 1 ] && die "the VM config does not load: $err"
  say "NOTE: this teleaid does not load $config ($err); rendering and detecting with firmware-config/teleaid.toml"
  detect_config="$here/../../firmware-config/teleaid.toml"
fi
rm -f "$run"/probe.*
render_config=$detect_config
poses=(
  "0,0,420,0,0,0"
  "35,-25,460,12,-8,6"
  "-45,20,390,-10,14,-18"
  "15,40,520,6,18,35"
  "-25,-35,360,-14,-10,-25"
  "10,5,600,4,-6,90"
)
npose=${#poses[@]}
mkdir -p "$run/overlay/vm/frames" "$run/overlay/usr/bin"
for i in "${!poses[@]}"; do
  "$teleaid" render --config "$render_config" --pose "${poses[$i]}" --noise 1.0 --blur 0.6 --seed $((i + 1)) \
    --out "$run/overlay/vm/frames/p$i.pgm" >/dev/null || die "teleaid render failed for pose ${poses[$i]}"
  f="$run/overlay/vm/frames/p$i.pgm"
  tail -c $((640 * 480)) "$f" >"${f%.pgm}.raw"
done
mkdir -p "$run/truth" && mv "$run"/overlay/vm/frames/*.json "$run/truth/" && rm -f "$run"/overlay/vm/frames/*.pgm

# ---- overlay initramfs: teleaid and its libraries, the config, the init script ------------------
ov="$run/overlay"
objcopy --strip-debug "$teleaid" "$run/teleaid.stripped"
copy_elf "$teleaid" "$ov"            # the libraries, at their paths
rm -f "$ov$teleaid"
cp "$run/teleaid.stripped" "$ov/usr/bin/teleaid"
for font in /usr/share/consolefonts/Lat15-Terminus32x16.psf.gz /usr/share/consolefonts/Lat15-Terminus16.psf.gz; do
  [ -f "$font" ] && mkdir -p "$ov$(dirname "$font")" && cp "$font" "$ov$font"
done
cp "$here/vm-init.sh" "$ov/init" && chmod +x "$ov/init"
[ -f "$here/vm-service.sh" ] && cp "$here/vm-service.sh" "$ov/vm/service-steps.sh" && chmod +x "$ov/vm/service-steps.sh"
cp "$config" "$ov/vm/teleaid-vm.toml"
cp "$detect_config" "$ov/vm/detect.toml"
cp "$modlist" "$ov/vm/modules.list"
cat >"$ov/vm/params" <<EOF
NPOSES=$npose
BUTTON_LINES="$button_lines"
VFB_MODE=1024x768-32@60
VFB_MEMORY=8388608
HAVE_RUN=$have_run
RUN_LOG_ARGS="$run_log_args"
export ASAN_OPTIONS="${ASAN_OPTIONS:-}" UBSAN_OPTIONS="${UBSAN_OPTIONS:-}"
EOF
(cd "$ov" && find . | cpio -o -H newc --quiet) >"$run/overlay.cpio"
cat "$base" "$run/overlay.cpio" >"$run/initramfs.cpio"
rm -f "$run/overlay.cpio"

# ---- boot ---------------------------------------------------------------------------------------
truncate -s 0 "$run/out.img" && truncate -s 256M "$run/out.img"
accel=(-accel tcg -cpu max)
if [ -r /dev/kvm ] && [ -w /dev/kvm ]; then accel=(-accel kvm -cpu host); fi
console="$run/console.log"
say "booting $ABI (${accel[1]}), console: $console"
t0=$(date +%s)
cpus=${VM_CPUS:-$(( $(nproc) >= 2 ? 2 : 1 ))}
nice -n 10 timeout "$timeout_s" qemu-system-x86_64 -nodefaults -no-reboot "${accel[@]}" -m "$memory" -smp "$cpus" \
  -display none -monitor none -serial "file:$console" \
  -kernel "$KERNEL" -initrd "$run/initramfs.cpio" \
  -append "console=ttyS0 panic=-1 loglevel=4 rdinit=/init" \
  -drive "file=$run/out.img,format=raw,if=virtio" -nic none >"$run/qemu.log" 2>&1
qemu_status=$?
t_vm=$(elapsed $t0)
if [ ! -s "$console" ]; then
  cat "$run/qemu.log"
  skip "qemu exited ($qemu_status) before the kernel printed anything: qemu cannot run here"
fi
[ $qemu_status -eq 124 ] && say "the VM did not power off within $timeout_s s"
grep -E '^(VM:|STEP )' "$console" | sed 's/^/  /'

# ---- judge --------------------------------------------------------------------------------------
mkdir -p "$run/out"
tar -xf "$run/out.img" -C "$run/out" 2>/dev/null || say "no results on the VM's disk"
# Debian's python3 (numpy from python3-numpy), not whatever an environment manager put first on PATH.
py=/usr/bin/python3; [ -x "$py" ] || py=python3
"$py" "$here/check-vm.py" --out "$run/out" --truth "$run/truth" --frames "$run/overlay/vm/frames" --console "$console" \
  --poses "$npose" --have-run "$have_run"
verdict=$?
[ $qemu_status -eq 0 ] || verdict=1
echo "vm-test: timings: setup ${t_setup} s, VM ${t_vm} s, whole test $(elapsed $t_start) s"
if [ $verdict -ne 0 ]; then
  echo "FAIL: the VM test failed; console log: $console, results: $run/out"
  exit 1
fi
echo "PASS: all VM steps passed"
[ "${VM_KEEP:-0}" = 1 ] || rm -f "$run/initramfs.cpio" "$run/out.img" "$run/teleaid.stripped"
exit 0
