#!/bin/bash
# Runs inside the VM that run-systemd-test.sh boots, as teleaid-systemd-test.service under
# systemd as PID 1: installs teleaid's .deb with dpkg -i and drives the installed unit through
# start, reload, a watchdog restart, an upgrade and a stop. One line per step,
#   step NAME PASS|FAIL detail
# goes to /dev/ttyS1 (a file on the host) and to /root/out/steps.txt; the journal and the
# details go to /root/out, written as a tar onto /dev/vdb at the end. Then the VM powers off.
# Usage (in the guest): systemd-steps.sh DIR   DIR holds old.deb, new.deb and params.
set -euo pipefail
dir=${1:?usage: systemd-steps.sh DIR}
# shellcheck source=/dev/null
. "$dir/params" # OLD_VERSION, NEW_VERSION
out=/root/out
mkdir -p "$out"
: >"$out/steps.txt"
failures=0
step() {
  local name=$1 verdict=$2
  shift 2
  [ "$verdict" = PASS ] || failures=$((failures + 1))
  # The guest's uptime at the verdict: where the time went.
  echo "step $name $verdict $* [t=$(uptime_s) s]" | tee -a "$out/steps.txt" >/dev/ttyS1
}
note() { echo "$*" >>"$out/details.txt"; }
prop() { systemctl show -p "$1" --value teleaid.service; }
# A snapshot of the unit for the details file (what a person would look at).
status() {
  {
    echo "---- $1"
    systemctl status --no-pager -l teleaid.service 2>&1 || true
  } >>"$out/details.txt"
}
uptime_s() { cut -d' ' -f1 /proc/uptime; }
now_ms() { echo $(($(date +%s%N) / 1000000)); }
# secs_since T0_MS: seconds since T0 (from now_ms), with milliseconds.
secs_since() { local d=$(($(now_ms) - $1)); printf '%d.%03d' $((d / 1000)) $((d % 1000)); }
# The journal of the unit since a cursor (systemd's lines and teleaid's own).
journal_since() { journalctl --no-pager -q -o cat --after-cursor="$1" -u teleaid.service; }
cursor() { journalctl --no-pager -q -n 0 --show-cursor | sed -n 's/^-- cursor: //p'; }
# shown frames from teleaid's Prometheus text file ([service] metrics_file).
frames_shown() { sed -n 's/^teleaid_frames_total{stage="shown"} \([0-9]*\).*/\1/p' /run/teleaid/teleaid.prom 2>/dev/null || true; }
# wait_for SECONDS COMMAND...: polls every 0.5 s until COMMAND succeeds; 1 on timeout.
wait_for() {
  local deadline=$(($(date +%s) + $1))
  shift
  until "$@"; do
    [ "$(date +%s)" -lt "$deadline" ] || return 1
    sleep 0.5
  done
}
is_active() { [ "$(prop ActiveState)" = active ]; }

finish() {
  local status=$?
  [ $status -eq 0 ] || step driver FAIL "the driver stopped at an unexpected error (status $status, line ${errline:-?})"
  echo "done failures=$failures" >/dev/ttyS1
  journalctl -b --no-pager -o short-monotonic >"$out/journal.txt" 2>&1 || true
  systemctl list-units --all --no-pager >"$out/units.txt" 2>&1 || true
  cp /etc/teleaid/teleaid.toml "$out/teleaid.toml" 2>/dev/null || true
  sync
  tar -cf /dev/vdb -C "$out" . && sync
  systemctl --no-block poweroff
}
errline=""
trap 'errline=$LINENO' ERR
trap finish EXIT

# ---- boot: systemd is PID 1 and the boot finished -------------------------------------------------
pid1=$(readlink /proc/1/exe)
state=$(systemctl is-system-running --wait 2>/dev/null || true)
failed=$(systemctl list-units --state=failed --no-legend --plain 2>/dev/null | awk '{print $1}' | tr '\n' ' ')
if [[ "$pid1" == */lib/systemd/systemd ]] && [ "$state" = running ]; then
  step boot PASS "PID 1 is $pid1 ($(systemctl --version | head -1)), system state '$state'"
else
  step boot FAIL "PID 1 is $pid1, system state '$state', failed units: ${failed:-none}"
fi

# ---- install: dpkg -i under systemd ----------------------------------------------------------------
# The package's postinst runs with /run/systemd/system present: it creates the user, enables the
# unit and reloads systemd, but a first install starts nothing (teleaid takes the camera and screen).
if dpkg -i "$dir/old.deb" >"$out/dpkg-install.txt" 2>&1; then
  version=$(dpkg-query -W -f='${Version}' teleaid)
  enabled=$(systemctl is-enabled teleaid.service 2>&1 || true)
  active=$(systemctl is-active teleaid.service 2>&1 || true)
  groups=$(id -nG teleaid 2>/dev/null || true)
  if [ "$version" = "$OLD_VERSION" ] && [ "$enabled" = enabled ] && [ "$active" = inactive ] &&
    [[ " $groups " == *" video "* ]] && [[ " $groups " == *" gpio "* ]]; then
    step install PASS "dpkg -i teleaid $version: unit $enabled and $active, user teleaid in groups: $groups"
  else
    step install FAIL "version '$version' (want $OLD_VERSION), unit '$enabled'/'$active' (want enabled/inactive), groups '$groups'"
  fi
else
  step install FAIL "dpkg -i failed: $(tail -3 "$out/dpkg-install.txt" | tr '\n' ' ')"
  exit 0
fi

# ---- notify: with the shipped config and no camera, no READY=1: the unit stays activating ---------
# The shipped /etc/teleaid/teleaid.toml names /dev/video0, /dev/fb0 and gpiochip0, none of which
# this VM has: teleaid retries with backoff and never says READY=1, so Type=notify keeps the unit
# in 'activating' (a Type=simple unit would be 'active' at once).
systemctl start --no-block teleaid.service
sleep 8
a=$(prop ActiveState) s=$(prop SubState) st=$(prop StatusText)
if [ "$a" = activating ] && [ "$s" = start ] && [ "$(prop Type)" = notify ]; then
  step notify_waits PASS "shipped config, no camera: 8 s after start still $a/$s (Type=notify, no READY=1); STATUS: ${st:-(none)}"
else
  step notify_waits FAIL "shipped config, no camera: $a/$s after 8 s (want activating/start); STATUS: $st"
fi
status "shipped config, no camera"
systemctl stop teleaid.service
systemctl reset-failed teleaid.service 2>/dev/null || true

# ---- configure: the admin's edit of the conffile ---------------------------------------------------
# The synthetic camera and a file-backed screen under /run/teleaid (RuntimeDirectory=: writable
# under ProtectSystem=strict), no button panel; no real-time threads or CPU pinning, which an
# emulated CPU cannot honour; the metrics file (frames shown) written every second. A 320x240
# picture on a 640x480 screen: under TCG each frame costs about 12 times what it does on the host,
# and at 640x480 a reload's pipeline restart (no WATCHDOG=1 meanwhile) took ~2.1 s, at the edge of
# WatchdogSec=2s (the reload step prints the gap). A marker line proves later that an upgrade
# kept the edit.
conf=/etc/teleaid/teleaid.toml
sed -i \
  -e '/^\[camera\]/,/^\[/ { s/^width = 640/width = 320/; s/^height = 480/height = 240/ }' \
  -e '/^\[camera\]/,/^\[/ { s/^fx = 580.0/fx = 290.0/; s/^fy = 580.0/fy = 290.0/; s/^cx = 319.5/cx = 159.5/; s/^cy = 239.5/cy = 119.5/ }' \
  -e '/^\[source\]/,/^\[/ s/^kind = "v4l2"/kind = "synthetic"\nfps = 15\ntrajectory = "still"/' \
  -e '/^\[source\]/,/^\[/ { /^fps = 60$/d }' \
  -e '/^\[display\]/,/^\[/ s|^kind = "fbdev"|kind = "file"\nfile = "/run/teleaid/screen.raw"\nfile_width = 640\nfile_height = 480|' \
  -e '/^\[buttons\]/,/^\[/ s/^kind = "gpio"/kind = "none"/' \
  -e 's/^realtime_priority = 50/realtime_priority = 0/' \
  -e 's/^metrics_interval_ms = 5000/metrics_interval_ms = 1000/' \
  -e 's/^\(capture_cpu\|vision_cpu\|display_cpu\) = [0-9]*/\1 = -1/' \
  "$conf"
echo "# edited by the systemd test: synthetic 320x240 camera, file screen" >>"$conf"
conf_sum=$(md5sum "$conf" | cut -d' ' -f1)
if check=$(teleaid check-config "$conf" 2>&1) && grep -q '^kind = "synthetic"' "$conf"; then
  step configure PASS "$conf edited (synthetic 320x240 camera, 640x480 file screen, no panel); check-config: $(echo "$check" | tail -1)"
else
  step configure FAIL "the edited config is refused: $(echo "$check" | tr '\n' ' ')"
fi

# ---- start: Type=notify reaches active ------------------------------------------------------------
t0=$(now_ms)
if systemctl start teleaid.service; then
  took=$(secs_since "$t0")
  pid=$(prop MainPID) a=$(prop ActiveState) s=$(prop SubState)
  if [ "$a" = active ] && [ "$s" = running ] && [ "$pid" -gt 0 ]; then
    step start PASS "systemctl start returned after $took s (at READY=1): $a/$s, MainPID $pid, STATUS: $(prop StatusText)"
  else
    step start FAIL "after systemctl start: $a/$s MainPID $pid"
  fi
else
  step start FAIL "systemctl start failed: $(prop Result)"
fi
status "after start"

# The watchdog is fed: 3 x WatchdogSec later the same process still runs, frames keep coming.
pid=$(prop MainPID)
f0=$(frames_shown)
sleep 6
f1=$(frames_shown)
if is_active && [ "$(prop MainPID)" = "$pid" ] && [ "$(prop NRestarts)" = 0 ] && [ -n "$f0" ] && [ -n "$f1" ] && [ "$f1" -gt "$f0" ]; then
  step watchdog_fed PASS "WatchdogUSec=$(prop WatchdogUSec): 6 s later still active, MainPID $pid, NRestarts 0, frames shown $f0 -> $f1"
else
  step watchdog_fed FAIL "6 s after start: $(prop ActiveState), MainPID $(prop MainPID) (was $pid), NRestarts $(prop NRestarts), frames shown '$f0' -> '$f1'"
fi

# ---- reload: SIGHUP through ExecReload, same process ----------------------------------------------
c=$(cursor)
pid=$(prop MainPID)
if systemctl reload teleaid.service; then
  wait_for 20 bash -c 'journalctl --no-pager -q -o cat --after-cursor="$1" -u teleaid.service | grep -q "reload: .* read, restarting the pipeline"' _ "$c" || true
  wait_for 20 is_active || true
  f0=$(frames_shown)
  sleep 3
  f1=$(frames_shown)
  line=$(journal_since "$c" | grep -m1 "reload: " || true)
  # The pipeline's restart gap, reload read to the first frame shown again (no WATCHDOG=1 in it).
  gap=$(journalctl --no-pager -q -o short-monotonic --after-cursor="$c" -u teleaid.service |
    awk -F'[][]' '/reload: .* read/ { t = $2 } t && /ready: frames reach the screen/ { printf "%.2f", $2 - t; exit }')
  dog=$(journal_since "$c" | grep -m1 "Watchdog timeout" || true)
  if is_active && [ "$(prop MainPID)" = "$pid" ] && [ -n "$line" ] && [ -n "$f1" ] && [ "$f1" -gt "${f0:-0}" ]; then
    step reload PASS "systemctl reload: still active, same MainPID $pid, journal: '$line', pipeline back in ${gap:-?} s (WatchdogSec 2 s), frames shown $f0 -> $f1"
  else
    step reload FAIL "after reload: $(prop ActiveState), MainPID $(prop MainPID) (was $pid), journal: '${line:-no reload line}' ${dog:+($dog: the restart took longer than WatchdogSec)}, gap ${gap:-?} s, frames '$f0' -> '$f1'"
  fi
else
  # Why the reload job failed, as systemd logged it (ExecReload= is a separate process).
  why=$(journal_since "$c" | grep -E "Failed|failed|status=" | head -3 | tr '\n' ' ')
  step reload FAIL "systemctl reload failed: $why"
fi

# ---- watchdog: a stalled pipeline is killed and restarted -----------------------------------------
# SIGUSR1 makes teleaid stall its vision thread: no frame reaches the screen, no WATCHDOG=1.
c=$(cursor)
pid=$(prop MainPID)
n0=$(prop NRestarts)
t0=$(date +%s)
kill -USR1 "$pid"
restarted() { [ "$(prop NRestarts)" -gt "$n0" ] && is_active && [ "$(prop MainPID)" != "$pid" ]; }
if wait_for 60 restarted; then
  j=$(journal_since "$c")
  timeout_line=$(echo "$j" | grep -m1 "Watchdog timeout" || true)
  result_line=$(echo "$j" | grep -m1 "Failed with result 'watchdog'" || true)
  if [ -n "$timeout_line" ] && [ -n "$result_line" ]; then
    step watchdog PASS "kill -USR1 $pid: '$timeout_line', '$result_line'; active again after $(($(date +%s) - t0)) s, MainPID $(prop MainPID), NRestarts $n0 -> $(prop NRestarts)"
  else
    step watchdog FAIL "restarted but the journal has no watchdog timeout: '$(echo "$j" | tail -5 | tr '\n' ' ')'"
  fi
else
  step watchdog FAIL "60 s after SIGUSR1: $(prop ActiveState)/$(prop SubState), MainPID $(prop MainPID) (was $pid), NRestarts $(prop NRestarts) (was $n0), Result $(prop Result)"
fi
status "after the watchdog restart"

# ---- upgrade: dpkg -i the newer build --------------------------------------------------------------
# The admin disables the unit first: an upgrade must keep that choice (deb-systemd-helper) and
# still restart the running service on the new binary (deb-systemd-invoke try-restart). No
# --force-conf*: stdin is /dev/null, so a conffile prompt would make dpkg fail here.
systemctl disable teleaid.service 2>>"$out/details.txt"
c=$(cursor)
pid=$(prop MainPID)
if dpkg -i "$dir/new.deb" </dev/null >"$out/dpkg-upgrade.txt" 2>&1; then
  wait_for 30 is_active || true
  version=$(dpkg-query -W -f='${Version}' teleaid)
  npid=$(prop MainPID)
  exe=$(readlink "/proc/$npid/exe" 2>/dev/null || echo none)
  exe_ino=$(stat -L -c %i "/proc/$npid/exe" 2>/dev/null || echo none)
  bin_ino=$(stat -c %i /usr/bin/teleaid)
  enabled=$(systemctl is-enabled teleaid.service 2>&1 || true)
  stopped=$(journal_since "$c" | grep -cE "^(Stopping|Stopped) teleaid" || true)
  leftovers=$(ls /etc/teleaid/ | grep -E 'dpkg-(new|dist|old)' || true)
  if [ "$version" = "$NEW_VERSION" ] && is_active && [ "$npid" != "$pid" ] && [ "$npid" -gt 0 ] &&
    [ "$exe_ino" = "$bin_ino" ] && [ "$stopped" -ge 1 ]; then
    step upgrade_restart PASS "dpkg -i $OLD_VERSION -> $version: restarted, MainPID $pid -> $npid running $exe (the new file, inode $bin_ino), active"
  else
    step upgrade_restart FAIL "version '$version', $(prop ActiveState), MainPID $pid -> $npid, exe $exe inode $exe_ino vs /usr/bin/teleaid $bin_ino, stop lines $stopped"
  fi
  if [ "$(md5sum "$conf" | cut -d' ' -f1)" = "$conf_sum" ] && grep -q "^# edited by the systemd test" "$conf" && [ -z "$leftovers" ]; then
    step upgrade_conffile PASS "$conf kept as edited (md5 $conf_sum, kind = \"$(sed -n '/^\[source\]/,/^\[/ s/^kind = "\(.*\)"/\1/p' "$conf")\"), no .dpkg-new/.dpkg-dist"
  else
    step upgrade_conffile FAIL "$conf changed by the upgrade (md5 $(md5sum "$conf" | cut -d' ' -f1), was $conf_sum), leftovers: ${leftovers:-none}"
  fi
  if [ "$enabled" = disabled ]; then
    step upgrade_enablement PASS "disabled by the admin before the upgrade: still $enabled after it"
  else
    step upgrade_enablement FAIL "disabled before the upgrade, '$enabled' after it"
  fi
  # Enabled again: a disabled unit that stops is unloaded by systemd at once, and `systemctl show`
  # would then print defaults (Result=success, status 0) whatever the process did.
  systemctl enable teleaid.service 2>>"$out/details.txt"
else
  step upgrade_restart FAIL "dpkg -i of the newer build failed: $(tail -3 "$out/dpkg-upgrade.txt" | tr '\n' ' ')"
fi
status "after the upgrade"

# ---- stop: clean exit ------------------------------------------------------------------------------
c=$(cursor)
pid=$(prop MainPID)
t0=$(now_ms)
if systemctl stop teleaid.service; then
  took=$(secs_since "$t0")
  a=$(prop ActiveState) r=$(prop Result) code=$(prop ExecMainCode) st=$(prop ExecMainStatus)
  j=$(journal_since "$c")
  bye=$(echo "$j" | grep -m1 "stopped: " || true)
  done_line=$(echo "$j" | grep -m1 "Deactivated successfully" || true)
  # A non-zero exit or a signal shows as "Main process exited, ..." and "Failed with result";
  # a stop that needed SIGKILL as "timed out" / "Killing".
  bad=$(echo "$j" | grep -m1 -E "Main process exited|Failed with result|timed out|SIGKILL|Killing" || true)
  # ExecMainCode 1 is CLD_EXITED: the process exited by itself (not killed by a signal).
  if [ "$a" = inactive ] && [ "$r" = success ] && [ "$code" = 1 ] && [ "$st" = 0 ] && [ -n "$bye" ] &&
    [ -n "$done_line" ] && [ -z "$bad" ]; then
    step stop PASS "systemctl stop took $took s: $a, Result=$r, MainPID $pid exited (code $code) with status $st; journal: '$bye', '$done_line'"
  else
    step stop FAIL "after stop: $a, Result=$r, ExecMainCode=$code ExecMainStatus=$st, journal: '${bye:-no stopped line}' '${done_line:-no Deactivated line}' ${bad:+($bad)}"
  fi
else
  step stop FAIL "systemctl stop failed"
fi
status "after stop"
