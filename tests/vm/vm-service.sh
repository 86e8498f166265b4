# Sourced by vm-init.sh once the devices work: `teleaid run` on vivid, vfb and gpio-sim.
# Writes under /out what check-vm.py judges: run.jsonl (teleaid's per-frame log), pose_windows.txt
# ("POSE FIRST LAST": byte offsets in run.jsonl of the frames logged while pose POSE was fed), fb-*.raw (screen dumps
# of the shown half, fb-*.info: pan, virtual size, bpp, stride), presses.txt and the service_* steps.
RUN_LOG=/out/run.jsonl
FB_BYTES_ALL=$((2 * fb_stride * ${fb_size#*,}))  # both halves when teleaid pans

# Marks in the log are byte offsets (tail -c seeks): counting lines of a log that grows by
# megabytes is too slow on emulated CPUs. check-vm.py turns them into line numbers.
log_lines() { stat -c %s "$RUN_LOG" 2>/dev/null || echo 0; }
found_after() {  # found frames in the log after byte offset $1
  tail -c +$(($1 + 1)) "$RUN_LOG" 2>/dev/null | grep -cE '"found": ?true'
}
deadline() { echo $(($(now_ms) + $1)); }
wait_found() {  # wait_found AFTER TIMEOUT_MS: until a found frame is logged after offset AFTER
  local end
  end=$(deadline "$2")
  while [ "$(now_ms)" -lt "$end" ]; do
    [ "$(found_after "$1")" -gt 0 ] && return 0
    usleep 100000
  done
  return 1
}
not_found_after() {  # frames without the target in the log after line $1
  tail -c +$(($1 + 1)) "$RUN_LOG" 2>/dev/null | grep -cE '"found": ?false'
}
wait_not_found() {  # wait_not_found AFTER TIMEOUT_MS
  local end
  end=$(deadline "$2")
  while [ "$(now_ms)" -lt "$end" ]; do
    [ "$(not_found_after "$1")" -gt 0 ] && return 0
    usleep 100000
  done
  return 1
}
# Switches vivid's output to the frames of $1 so that every frame logged afterwards shows it: the
# output stops, a frame without the target is logged (the old pose is gone), the new one starts
# and a frame with the target is logged. Returns non-zero if either wait timed out.
switch_pose() {
  local ok=0
  stop_output
  wait_not_found "$(log_lines)" 20000 || ok=1
  local mark=$(log_lines)
  start_output "$1"
  wait_found "$mark" 30000 || ok=1
  return $ok
}
alive() { kill -0 "$TPID" 2>/dev/null; }
fb_dump() {  # fb_dump NAME: the screen shown (the half panned to), retried if a flip came between
  local k=0 pan1 pan2 yres=${fb_size#*,} stopped=0
  # teleaid pans only to a finished picture and then draws into the other half: frozen, the half
  # panned to is whole. Unfrozen, an even number of flips during the slow dd (TCG) would pass the
  # pan check below with a half-drawn picture read.
  if [ -n "${TPID:-}" ] && kill -STOP "$TPID" 2>/dev/null; then stopped=1; fi
  while [ $k -lt 5 ]; do
    pan1=$(cat $FB/pan)
    dd if=/dev/fb0 of=/out/fb-$1.raw bs="$fb_stride" skip="${pan1#*,}" count="$yres" 2>/dev/null
    pan2=$(cat $FB/pan)
    [ "$pan1" = "$pan2" ] && break
    k=$((k + 1))
  done
  [ $stopped -eq 1 ] && kill -CONT "$TPID" 2>/dev/null
  echo "$pan1 $(cat $FB/virtual_size) $(cat $FB/bits_per_pixel) $fb_stride" >/out/fb-$1.info
}
press() {  # press LINE clean|bouncy: a press (line pulled low: active low) and its release
  if [ "$2" = bouncy ]; then
    # Contact bounce: the level chatters for a few ms on press and on release.
    for level in down up down up down; do pull "$1" pull-$level; usleep 2000; done
    usleep 200000
    for level in up down up down up; do pull "$1" pull-$level; usleep 2000; done
  else
    pull "$1" pull-down; usleep 200000; pull "$1" pull-up
  fi
  echo "$1 $2 $(now_ms)" >>/out/presses.txt
  wait_frames 3 5000  # the frames after the press carry the change
}
wait_frames() {  # wait_frames N TIMEOUT_MS: until N more frames are logged
  local end start
  end=$(deadline "$2"); start=$(log_lines)
  while [ "$(now_ms)" -lt "$end" ]; do
    [ "$(tail -c +$((start + 1)) "$RUN_LOG" | grep -c .)" -ge "$1" ] && return 0
    usleep 100000
  done
  return 1
}
line_of() {  # the offset of the line named $1
  local i=0 n
  for n in $BUTTON_LINES; do [ "$n" = "$1" ] && { echo $i; return; }; i=$((i + 1)); done
  echo -1
}

# ---- start --------------------------------------------------------------------------------------
dd if=/dev/zero of=/dev/fb0 bs=65536 count=$(((FB_BYTES_ALL + 65535) / 65536)) 2>/dev/null
fb_dump before
start_output /vm/frames/p0.raw
usleep 500000
t0=$(now_ms)
chrt -o 0 /usr/bin/teleaid run --config /vm/teleaid-vm.toml $RUN_LOG_ARGS >/out/run.stdout 2>/out/run.log &
TPID=$!
if wait_found 0 60000 && alive; then
  step service_start PASS "teleaid run up, first pose logged $(($(now_ms) - t0)) ms after start"
else
  step service_start FAIL "no found frame within 60 s (alive: $(alive && echo yes || echo no)); see run.log"
fi

# ---- poses: each fed for a while; the log lines of its steady part are judged on the host -------
if alive; then
  : >/out/pose_windows.txt
  for i in $(seq 0 $((NPOSES - 1))); do
    switch_pose /vm/frames/p$i.raw || log "pose $i: the switch timed out"
    first=$(log_lines)
    usleep 2000000
    last=$(log_lines)
    echo "$i $first $last" >>/out/pose_windows.txt
    fb_dump p$i
  done
  step service_pose INFO "$NPOSES poses fed; judged on the host"
fi

# ---- buttons: toggles seen on the screen, goal set and saved ------------------------------------
if alive; then
  switch_pose /vm/frames/p0.raw || log "buttons: the switch to pose 0 timed out"
  usleep 1000000
  : >/out/presses.txt
  fb_dump b0                                           # all elements on
  press "$(line_of btn_crosshairs)" clean;  fb_dump b1 # crosshairs off
  press "$(line_of btn_wireframe)" bouncy;  fb_dump b2 # and the wireframe off
  press "$(line_of btn_crosshairs)" bouncy; fb_dump b3 # crosshairs on again
  press "$(line_of btn_wireframe)" clean;   fb_dump b4 # wireframe on again
  press "$(line_of btn_goal_set)" bouncy
  press "$(line_of btn_goal_save)" clean
  cp /out/goal.toml /out/goal-saved.toml 2>/dev/null
  before_tracking=$(log_lines)
  press "$(line_of btn_tracking)" bouncy               # tracking off
  off_lines=$(log_lines)
  press "$(line_of btn_tracking)" clean                # and on
  echo "$before_tracking $off_lines $(log_lines)" >/out/tracking_windows.txt
  step service_buttons INFO "$(wc -l </out/presses.txt) presses sent; judged on the host"
fi

# ---- replug: vivid unbound and bound again while teleaid runs ----------------------------------
if alive; then
  switch_pose /vm/frames/p0.raw || log "replug: the switch to pose 0 timed out"
  lines_before=$(log_lines)
  echo vivid.0 >/sys/bus/platform/drivers/vivid/unbind
  t_unbind=$(now_ms)
  stop_output
  usleep 3000000
  fb_dump unplugged
  alive_unplugged=$(alive && echo yes || echo no)
  echo vivid.0 >/sys/bus/platform/drivers/vivid/bind
  t_bind=$(now_ms)
  wait_video vivid-000-vid-cap 10000 >/dev/null && wait_video vivid-000-vid-out 10000 >/dev/null
  CAP=$(find_video vivid-000-vid-cap); OUT=$(find_video vivid-000-vid-out)
  # A freshly bound vivid is back at 1280x720 (and, loaded with ccs_cap_mode=0, cannot scale):
  # teleaid refuses that size and retries, and the test sets 640x480 again between its attempts
  # (the driver refuses while buffers are held).
  end=$(deadline 20000)
  until v4l2-ctl -d "$CAP" --set-dv-bt-timings index=0 >/dev/null 2>&1; do
    [ "$(now_ms)" -lt "$end" ] || { log "replug: S_DV_TIMINGS still refused after 20 s"; break; }
    usleep 50000
  done
  v4l2-ctl -d "$CAP" -v width=640,height=480,pixelformat=GREY,field=none 2>/dev/null
  v4l2-ctl -d "$CAP" -c osd_text_mode=2,loop_video=1
  v4l2-ctl -d "$OUT" --set-dv-bt-timings index=0 && v4l2-ctl -d "$OUT" -x width=640,height=480,pixelformat=GREY,field=none
  start_output /vm/frames/p0.raw
  lines_bind=$(log_lines)
  if wait_found "$lines_bind" 30000 && alive; then
    recovery=$(($(now_ms) - t_bind))
    step service_replug PASS "tracking again $recovery ms after the rebind (unplugged 3 s, teleaid alive throughout: $alive_unplugged, same pid $TPID)"
  else
    step service_replug FAIL "no found frame within 30 s of the rebind (alive while unplugged: $alive_unplugged, now: $(alive && echo yes || echo no))"
  fi
  echo "$lines_before $t_unbind $t_bind $lines_bind" >/out/replug.txt
fi

# ---- stop ---------------------------------------------------------------------------------------
if alive; then
  kill -TERM "$TPID"
  k=0
  while alive && [ $k -lt 100 ]; do usleep 100000; k=$((k + 1)); done
  if alive; then
    kill -KILL "$TPID"; wait "$TPID" 2>/dev/null
    step service_stop FAIL "teleaid did not stop within 10 s of SIGTERM"
  else
    wait "$TPID"; rc=$?
    fb_dump after
    [ $rc -eq 0 ] && step service_stop PASS "SIGTERM: exit status 0 after $((k * 100)) ms" ||
      step service_stop FAIL "SIGTERM: exit status $rc"
  fi
else
  wait "$TPID" 2>/dev/null; rc=$?
  step service_stop FAIL "teleaid was not running at the end (exit status $rc)"
fi
stop_output
