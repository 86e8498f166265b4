#!/bin/busybox sh
# PID 1 of the test VM (busybox initramfs built by run-vm-test.sh). Loads vivid, vfb and gpio-sim,
# drives teleaid through the real device paths and writes what it saw under /out; run-vm-test.sh
# reads /out back from the virtio disk (a plain tar on /dev/vda) and judges it with check-vm.py.
# Lines starting "VM:" on the console are progress; "STEP" lines are verdicts.
/bin/busybox --install -s /bin
export PATH=/bin:/sbin:/usr/bin:/usr/sbin
mount -t proc proc /proc
mount -t sysfs sysfs /sys
mount -t devtmpfs devtmpfs /dev
exec </dev/console >/dev/console 2>&1
mkdir -p /tmp /out /config /run
mount -t tmpfs tmpfs /tmp
mount -t tmpfs tmpfs /run
. /vm/params   # also exports the host's ASAN_OPTIONS/UBSAN_OPTIONS for a sanitizer build of teleaid
# This shell drives the test (frames, presses, replug) at SCHED_FIFO: emulated CPUs are slow and
# teleaid keeps them busy; the test's timing (bounces a few ms apart) must not depend on that.
# teleaid itself is started back at SCHED_OTHER.
chrt -f -p 10 $$ >/dev/null 2>&1 || echo "VM: chrt failed: the driver runs at normal priority"

log() { echo "VM: $*"; }
# STEP NAME PASS|FAIL|INFO DETAIL: the verdict of one check, on the console and in /out/steps.txt.
step() { echo "STEP $*"; echo "$*" >>/out/steps.txt; }
now_ms() { read -r up _ </proc/uptime; echo "${up%.*}${up#*.}0"; }
finish() {
  log "collecting /out"
  dmesg >/out/dmesg.txt 2>&1
  sync
  if [ -b /dev/vda ]; then tar -cf /dev/vda -C /out . && sync && log "results written"; else log "no /dev/vda"; fi
  poweroff -f
}
trap finish EXIT
: >/out/steps.txt
log "kernel $(uname -r), $(grep -c ^processor /proc/cpuinfo) cpu, boot took $(cut -d' ' -f1 /proc/uptime) s"

# ---- 1. modules ----------------------------------------------------------------------------------
# /vm/modules.list: "name path" in load order (dependencies first, as modprobe --show-depends gave).
loaded_ok=1
while read -r name path; do
  args=""
  case "$name" in
    # Only the capture and output nodes, one HDMI input and one HDMI output (so a freshly bound
    # vivid starts on HDMI), and the video looped from output into capture.
    # No cropping, composing or scaling (ccs_*_mode=0): a capture size other than the DV timings'
    # is refused, as from a real HDMI receiver, instead of scaled (which would end the loop).
    vivid) args="n_devs=1 node_types=0x101 num_inputs=1 input_types=0x3 num_outputs=1 output_types=0x1 ccs_cap_mode=0 ccs_out_mode=0" ;;
    vfb) args="vfb_enable=1 videomemorysize=$VFB_MEMORY mode_option=$VFB_MODE" ;;
  esac
  if ! insmod "$path" $args 2>/tmp/insmod.err; then
    grep -q "File exists" /tmp/insmod.err || { loaded_ok=0; log "insmod $name failed: $(cat /tmp/insmod.err)"; }
  fi
done </vm/modules.list
mount -t configfs configfs /config || loaded_ok=0
# fbcon takes vfb over as a text console and blinks its cursor into the picture: unbind it, so
# /dev/fb0 holds only what is written to it.
for vt in /sys/class/vtconsole/vtcon*; do
  grep -q "frame buffer" "$vt/name" 2>/dev/null && echo 0 >"$vt/bind"
done
[ $loaded_ok -eq 1 ] && step modules PASS "vivid vfb gpio-sim loaded" || step modules FAIL "a module did not load"

find_video() {  # the /dev/videoN whose sysfs name is $1
  for d in /sys/class/video4linux/video*; do
    [ "$(cat "$d/name" 2>/dev/null)" = "$1" ] && { echo "/dev/${d##*/}"; return 0; }
  done
  return 1
}
wait_video() {  # waits up to $2 ms for the node named $1 to appear
  local t=0
  while [ $t -lt "$2" ]; do find_video "$1" && return 0; usleep 20000; t=$((t + 20)); done
  return 1
}

# gpio-sim: one bank, lines named as the config's button map.
GS=/config/gpio-sim/teleaid
mkdir -p $GS/gpio-bank0
set -- $BUTTON_LINES
echo $# >$GS/gpio-bank0/num_lines
echo teleaid-buttons >$GS/gpio-bank0/label
i=0
for n in $BUTTON_LINES; do
  mkdir -p $GS/gpio-bank0/line$i
  echo "$n" >$GS/gpio-bank0/line$i/name
  i=$((i + 1))
done
echo 1 >$GS/live
GS_DEV=$(cat $GS/dev_name 2>/dev/null)
GS_CHIP=$(cat $GS/gpio-bank0/chip_name 2>/dev/null)
GS_SYSFS=/sys/devices/platform/$GS_DEV/$GS_CHIP
log "gpio-sim: $GS_DEV $GS_CHIP"
pull() { echo "$2" >"$GS_SYSFS/sim_gpio$1/pull"; }   # pull LINE pull-up|pull-down
for i in $(seq 0 $(($(echo $BUTTON_LINES | wc -w) - 1))); do pull $i pull-up 2>/dev/null; done

CAP=$(find_video vivid-000-vid-cap)
OUT=$(find_video vivid-000-vid-out)
ls -l /dev/video* /dev/fb* /dev/gpiochip* >/out/devices.txt 2>&1
if [ -n "$CAP" ] && [ -n "$OUT" ] && [ -c /dev/fb0 ] && [ -c "/dev/$GS_CHIP" ]; then
  step devices PASS "capture $CAP output $OUT fb /dev/fb0 gpio /dev/$GS_CHIP"
else
  step devices FAIL "capture '$CAP' output '$OUT' fb $(ls /dev/fb0 2>&1) gpio '$GS_CHIP'"
fi

# vivid: HDMI in and out at DV timings index 0 (640x480p60), GREY 640x480 progressive, no OSD text,
# output looped into capture. Returns non-zero when the driver refuses a setting.
setup_vivid() {
  v4l2-ctl -d "$CAP" -i 0 --set-dv-bt-timings index=0 &&
  v4l2-ctl -d "$CAP" -v width=640,height=480,pixelformat=GREY,field=none &&
  v4l2-ctl -d "$CAP" -c osd_text_mode=2,loop_video=1 &&
  v4l2-ctl -d "$OUT" -o 0 --set-dv-bt-timings index=0 &&
  v4l2-ctl -d "$OUT" -x width=640,height=480,pixelformat=GREY,field=none
}
OUT_PID=""
start_output() {  # loops the raw frames of $1 into vivid's output
  v4l2-ctl -d "$OUT" --stream-out-mmap=4 --stream-from="$1" --stream-loop >/tmp/out-stream.log 2>&1 &
  OUT_PID=$!
}
stop_output() { [ -n "$OUT_PID" ] && kill "$OUT_PID" 2>/dev/null; wait "$OUT_PID" 2>/dev/null; OUT_PID=""; }
to_pgm() { { printf 'P5\n640 480\n255\n'; cat "$1"; } >"$2"; }
FRAME_BYTES=$((640 * 480))

# ---- 2. the camera path: rendered frames through vivid's loop, detected inside the VM ------------
if [ -n "$CAP" ] && setup_vivid >/tmp/setup.log 2>&1; then
  v4l2-ctl -d "$CAP" --all >/out/vivid-cap.txt 2>&1
  mkdir -p /out/loop
  exact=0
  for i in $(seq 0 $((NPOSES - 1))); do
    start_output /vm/frames/p$i.raw
    usleep 800000
    v4l2-ctl -d "$CAP" --stream-mmap=4 --stream-count=6 --stream-to=/tmp/cap.raw >/tmp/cap.log 2>&1 ||
      log "capture of pose $i failed: $(tail -2 /tmp/cap.log)"
    stop_output
    # The last frame captured is the one judged; byte-exact agreement with what was sent is
    # recorded (vivid copies the output buffer), and detection runs on what came back.
    size=$(stat -c %s /tmp/cap.raw 2>/dev/null || echo 0)
    if [ "$size" -ge $FRAME_BYTES ]; then
      tail -c $FRAME_BYTES /tmp/cap.raw >/tmp/last.raw
      cmp -s /tmp/last.raw /vm/frames/p$i.raw && exact=$((exact + 1))
      to_pgm /tmp/last.raw /out/loop/cap$i.pgm
    fi
    echo "$i $size" >>/out/loop/sizes.txt
  done
  step loop_bytes $([ $exact -eq "$NPOSES" ] && echo PASS || echo FAIL) "$exact/$NPOSES captured frames byte-identical to the frames sent"
  ls /out/loop/cap*.pgm >/dev/null 2>&1 &&
    /usr/bin/teleaid detect --config /vm/detect.toml /out/loop/cap*.pgm >/out/loop/detect.jsonl 2>/out/loop/detect.err
  log "detect: $(wc -l </out/loop/detect.jsonl 2>/dev/null) lines"
  # The capture path without libv4l2 ([source] libv4l2 = "no": libcamerify's V4L2 layer sees
  # only the program's own calls): teleaid records the same device, and the last frame it wrote
  # is byte-identical to the frame sent.
  if [ -x /usr/bin/teleaid ]; then
    printf '[source]\nkind = "v4l2"\ndevice = "%s"\npixel_format = "GREY"\nlibv4l2 = "no"\n' "$CAP" >/tmp/direct.toml
    start_output /vm/frames/p0.raw
    usleep 800000
    /usr/bin/teleaid record --config /tmp/direct.toml --out /tmp/direct.y4m --frames 6 >/tmp/direct.log 2>&1
    rc=$?
    stop_output
    cp /tmp/direct.log /out/direct.log 2>/dev/null
    tail -c $FRAME_BYTES /tmp/direct.y4m >/tmp/direct-last.raw 2>/dev/null
    if [ $rc -eq 0 ] && grep -q "without libv4l2" /tmp/direct.log && cmp -s /tmp/direct-last.raw /vm/frames/p0.raw; then
      step direct_capture PASS "teleaid record without libv4l2: $(grep -o 'from .*' /tmp/direct.log | head -1); last frame byte-identical to the frame sent"
    else
      step direct_capture FAIL "teleaid record without libv4l2: exit $rc, $(tail -2 /tmp/direct.log | tr '\n' ' ')"
    fi
  fi
else
  step loop_bytes FAIL "vivid setup failed: $(tail -3 /tmp/setup.log 2>/dev/null)"
fi

# ---- 3. fbdev: the screen's geometry and a write/read-back through /dev/fb0 ----------------------
FB=/sys/class/graphics/fb0
if [ -c /dev/fb0 ]; then
  fb_size=$(cat $FB/virtual_size); fb_bpp=$(cat $FB/bits_per_pixel); fb_stride=$(cat $FB/stride)
  echo "name=$(cat $FB/name) virtual_size=$fb_size bpp=$fb_bpp stride=$fb_stride" >/out/fb.txt
  fb_bytes=$((fb_stride * ${fb_size#*,}))
  # Random bytes, the size of the visible screen.
  head -c $fb_bytes /dev/urandom >/tmp/pattern.bin
  dd if=/tmp/pattern.bin of=/dev/fb0 bs=4096 2>/dev/null
  dd if=/dev/fb0 of=/tmp/readback.bin bs=4096 count=$(((fb_bytes + 4095) / 4096)) 2>/dev/null
  head -c $fb_bytes /tmp/readback.bin >/tmp/readback.cut
  if cmp -s /tmp/pattern.bin /tmp/readback.cut; then
    step fb_readback PASS "$fb_bytes bytes written and read back through /dev/fb0 ($fb_size, $fb_bpp bpp, stride $fb_stride)"
  else
    step fb_readback FAIL "read back differs ($(cmp /tmp/pattern.bin /tmp/readback.cut 2>&1 | head -1))"
  fi
  dd if=/dev/zero of=/dev/fb0 bs=4096 count=$(((fb_bytes + 4095) / 4096)) 2>/dev/null
else
  step fb_readback FAIL "no /dev/fb0"
fi

# ---- 4. gpio-sim through libgpiod's tools: names, levels and edges -------------------------------
if [ -c "/dev/$GS_CHIP" ]; then
  gpioinfo "$GS_CHIP" >/out/gpioinfo.txt 2>&1
  names_ok=1
  for n in $BUTTON_LINES; do grep -q "\"$n\"" /out/gpioinfo.txt || names_ok=0; done
  levels=""
  pull 0 pull-down; levels="$levels$(gpioget "$GS_CHIP" 0)"
  pull 0 pull-up; levels="$levels$(gpioget "$GS_CHIP" 0)"
  # Clean presses: each gives a falling and a rising edge.
  presses=5
  gpiomon -n $((2 * presses)) -F '%e %o %s.%n' "$GS_CHIP" 1 >/out/gpiomon.txt 2>&1 &
  mon=$!
  k=0  # until gpiomon holds the line
  until gpioinfo "$GS_CHIP" 2>/dev/null | grep -E '^\s*line\s+1:' | grep -q '"gpiomon"'; do
    k=$((k + 1)); [ $k -gt 100 ] && break; usleep 100000
  done
  for k in $(seq 1 $presses); do pull 1 pull-down; usleep 100000; pull 1 pull-up; usleep 100000; done
  usleep 500000
  kill $mon 2>/dev/null; wait $mon 2>/dev/null
  falling=$(grep -c '^0 1 ' /out/gpiomon.txt); rising=$(grep -c '^1 1 ' /out/gpiomon.txt)
  if [ $names_ok -eq 1 ] && [ "$levels" = "01" ] && [ "$falling" -eq $presses ] && [ "$rising" -eq $presses ]; then
    step gpio_tools PASS "line names match, levels $levels, presses seen/sent $falling/$presses (rising $rising)"
  else
    step gpio_tools FAIL "names_ok=$names_ok levels=$levels (want 01) falling=$falling rising=$rising of $presses"
  fi
else
  step gpio_tools FAIL "no /dev/$GS_CHIP"
fi

# ---- 5. the service: teleaid run on the three devices (when it exists) ---------------------------
if [ -x /vm/service-steps.sh ] && [ "$HAVE_RUN" = 1 ]; then
  . /vm/service-steps.sh
else
  step service INFO "teleaid run not available in this build: service steps not run"
fi
log "done"
