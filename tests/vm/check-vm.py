#!/usr/bin/env python3
"""Judges what the test VM wrote under /out (tests/vm/vm-init.sh) against the rendered truth.

Prints one verdict line per step, "PASS name: detail" or "FAIL name: detail", and exits 1 if any
step failed or a required step is missing.
"""
import argparse
import json
import math
import os
import re
import sys

# Pose agreement on the looped frames: the frames come back byte for byte, so this is the detector's
# own accuracy on these renders (a few tenths of a mm and degree); the bound catches a wrong frame,
# size, stride or pixel format on the V4L2 path, which moves the pose by far more.
MAX_TRANSLATION_MM = 2.0
MAX_ROTATION_DEG = 1.0
# The crosshairs' colours, P1..P5 (include/teleaid/display/overlay.hpp, aid_colour::kCrosshair).
CROSSHAIR_RGB = [(255, 64, 64), (64, 255, 64), (64, 160, 255), (255, 255, 0), (255, 64, 255)]
WIREFRAME_RGB = (0, 230, 255)
# Presses vm-service.sh sends: crosshairs, wireframe, crosshairs, wireframe, goal set, goal save,
# tracking off, tracking on.
PRESSES = 8
BOUNCY_PRESSES = 4
DEBOUNCE_MS = 20  # tests/vm/teleaid-vm.toml
EDGE_LINE = re.compile(r"gpio: line '([^']+)' (active|inactive) at (-?\d+) ns")


def debounced_presses(edges, debounce_ns):
    """Presses of one line by the integrating debounce (include/teleaid/input/debounce.hpp): the
    level counts once unchanged for debounce_ns; a press is a settled change to active."""
    presses, stable = 0, False
    for k, (t, level) in enumerate(edges):
        settled = k + 1 == len(edges) or edges[k + 1][0] - t >= debounce_ns
        if settled and level != stable:
            stable = level
            presses += stable
    return presses


def read_jsonl(path):
    out = []
    if not os.path.exists(path):
        return out
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line:
                out.append(json.loads(line))
    return out


def matrix(T):
    """4x4 row-major (a list of 16 or of 4 rows) as rows."""
    if len(T) == 4 and isinstance(T[0], list):
        return T
    return [T[4 * r:4 * r + 4] for r in range(4)]


def pose_error(T_est, T_true):
    """Translation error in mm and rotation angle of R_true^T R_est in degrees."""
    A, B = matrix(T_est), matrix(T_true)
    dt = math.sqrt(sum((A[r][3] - B[r][3]) ** 2 for r in range(3)))
    trace = sum(B[k][r] * A[k][r] for r in range(3) for k in range(3))  # tr(B^T A)
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0))))
    return dt, angle


class Verdicts:
    def __init__(self):
        self.failed = False

    def report(self, ok, name, detail):
        print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}")
        self.failed = self.failed or not ok

    def info(self, name, detail):
        print(f"INFO {name}: {detail}")


def check_loop_poses(v, out, truth_dir, poses):
    detections = read_jsonl(os.path.join(out, "loop", "detect.jsonl"))
    by_image = {os.path.basename(d.get("image", "")): d for d in detections}
    worst_t = worst_r = 0.0
    found = 0
    lines = []
    for i in range(poses):
        with open(os.path.join(truth_dir, f"p{i}.json")) as f:
            truth = json.load(f)
        d = by_image.get(f"cap{i}.pgm")
        if not d or not d.get("found"):
            lines.append(f"pose {i}: not found ({d.get('reason') if d else 'no detection'})")
            continue
        found += 1
        dt, dr = pose_error(d["T_camera_target"], truth["T_camera_target"])
        worst_t, worst_r = max(worst_t, dt), max(worst_r, dr)
        lines.append(f"pose {i}: {dt:.3f} mm {dr:.3f} deg")
    for line in lines:
        v.info("loop_pose", line)
    ok = found == poses and worst_t <= MAX_TRANSLATION_MM and worst_r <= MAX_ROTATION_DEG
    v.report(ok, "loop_pose", f"{found}/{poses} looped frames detected, worst pose error {worst_t:.3f} mm "
             f"{worst_r:.3f} deg (bounds {MAX_TRANSLATION_MM} mm, {MAX_ROTATION_DEG} deg)")


def load_screen(out, name):
    """The dumped screen as an (h, w, 3) array of the colour bytes (their order does not matter:
    grey is equal in all three), or None."""
    import numpy as np
    raw_path, info_path = os.path.join(out, f"fb-{name}.raw"), os.path.join(out, f"fb-{name}.info")
    if not (os.path.exists(raw_path) and os.path.exists(info_path)):
        return None
    with open(info_path) as f:
        _pan, size, bpp, stride = f.read().split()
    width, _ = (int(x) for x in size.split(","))
    if int(bpp) != 32:
        raise SystemExit(f"check-vm: screen dumps at {bpp} bpp are not handled")
    data = np.fromfile(raw_path, dtype=np.uint8)
    stride = int(stride)
    rows = data.size // stride
    return data[: rows * stride].reshape(rows, stride)[:, : width * 4].reshape(rows, width, 4)[:, :, :3]


def find_video(screen, frame):
    """Top-left of the camera picture on the screen: where sampled grey pixels agree best."""
    import numpy as np
    h, w = frame.shape
    sh, sw, _ = screen.shape
    rng = np.random.default_rng(1)
    ys, xs = rng.integers(0, h, 400), rng.integers(0, w, 400)
    want = frame[ys, xs][:, None]
    best = (-1, 0, 0)
    grey = screen[:, :, 1]
    for oy in range(0, sh - h + 1):
        rows = grey[oy + ys]  # (400, sw)
        cols = xs[:, None] + np.arange(0, sw - w + 1)[None, :]
        hits = (np.take_along_axis(rows, cols, axis=1) == want).sum(axis=0)
        ox = int(hits.argmax())
        if hits[ox] > best[0]:
            best = (int(hits[ox]), ox, oy)
    return best[1], best[2], best[0] / len(ys)


def coloured(screen):
    """Pixels that are not grey: the overlay's colours (the video is grey)."""
    return (screen[:, :, 0] != screen[:, :, 1]) | (screen[:, :, 1] != screen[:, :, 2])


def check_service(v, out, truth_dir, poses, frames_dir):
    import numpy as np
    log = read_jsonl(os.path.join(out, "run.jsonl"))
    # vm-service.sh marks the log by byte offsets: the line an offset falls in.
    log_bytes = b""
    if os.path.exists(os.path.join(out, "run.jsonl")):
        with open(os.path.join(out, "run.jsonl"), "rb") as f:
            log_bytes = f.read()

    def line_at(offset):
        return log_bytes.count(b"\n", 0, offset)

    truths = []
    for i in range(poses):
        with open(os.path.join(truth_dir, f"p{i}.json")) as f:
            truths.append(json.load(f))

    # Poses: the log lines taken while each pose was fed, after it settled.
    windows_path = os.path.join(out, "pose_windows.txt")
    if not log:
        v.report(False, "service_pose", "teleaid run wrote no per-frame log (run.jsonl)")
    elif os.path.exists(windows_path):
        worst_t = worst_r = 0.0
        judged = missing = 0
        with open(windows_path) as f:
            for line in f:
                i, first, last = (int(x) for x in line.split())
                first, last = line_at(first), line_at(last)
                window = [e for e in log[first:last] if e.get("found")]
                if not window:
                    missing += 1
                    v.info("service_pose", f"pose {i}: no found frame in log lines {first}..{last}")
                    continue
                # vm-service.sh switches poses so that every frame logged in the window shows pose i.
                errs = [pose_error(e["T_camera_target"], truths[i]["T_camera_target"]) for e in window]
                wt, wr = max(e[0] for e in errs), max(e[1] for e in errs)
                worst_t, worst_r = max(worst_t, wt), max(worst_r, wr)
                judged += len(window)
                v.info("service_pose", f"pose {i}: {len(window)}/{last - first} frames found, worst {wt:.3f} mm {wr:.3f} deg")
        ok = missing == 0 and worst_t <= MAX_TRANSLATION_MM and worst_r <= MAX_ROTATION_DEG
        v.report(ok, "service_pose", f"{poses - missing}/{poses} poses tracked by teleaid run over /dev/video0, "
                 f"{judged} frames, worst pose error {worst_t:.3f} mm {worst_r:.3f} deg")
    else:
        v.report(False, "service_pose", "the pose step did not run")

    # Screen: the camera picture on /dev/fb0 and the crosshairs at the truth points.
    frame0 = np.fromfile(os.path.join(frames_dir, "p0.raw"), dtype=np.uint8).reshape(480, 640)
    shots = {n: load_screen(out, n) for n in ["p0", "b0", "b1", "b2", "b3", "b4"]}
    if shots["p0"] is None:
        v.report(False, "service_screen", "no screen dump")
        return
    ox, oy, hit = find_video(shots["p0"], frame0)
    video = shots["p0"][oy:oy + 480, ox:ox + 640, 1]
    plain = ~coloured(shots["p0"][oy:oy + 480, ox:ox + 640])
    same = float((video[plain] == frame0[plain]).mean()) if plain.any() else 0.0
    v.report(same >= 0.9, "service_screen", f"camera picture at ({ox}, {oy}) on /dev/fb0, {100 * same:.1f}% of "
             "its non-overlay pixels equal to the frame fed to vivid")

    # Buttons, as the screen shows them: b0 all on; b1 crosshairs off; b2 wireframe off too;
    # b3 crosshairs on again (alone: they must sit on the truth points); b4 wireframe on again.
    if any(shots[n] is None for n in ["b0", "b1", "b2", "b3", "b4"]):
        v.report(False, "service_buttons", "screen dumps of the button step missing")
        return
    # Each element by its own colours (overlay.hpp): the crosshairs' five and the wireframe's.
    def has(name, colours):
        shot = shots[name][oy:oy + 480, ox:ox + 640].astype(np.int32)
        n = 0
        for c in colours:
            rgb = np.array(c)
            n += int(((shot == rgb).all(axis=2) | (shot == rgb[::-1]).all(axis=2)).sum())
        return n
    names = ["b0", "b1", "b2", "b3", "b4"]
    cross = {n: has(n, CROSSHAIR_RGB) for n in names}
    wire = {n: has(n, [WIREFRAME_RGB]) for n in names}
    v.info("service_buttons", "crosshair / wireframe pixels: " + ", ".join(f"{n} {cross[n]}/{wire[n]}" for n in names))
    on = lambda d, n: d[n] >= 20
    toggles = [
        ("crosshairs off (clean press)", on(cross, "b0") and not on(cross, "b1") and on(wire, "b1")),
        ("wireframe off (bouncy press)", not on(wire, "b2") and not on(cross, "b2")),
        ("crosshairs on (bouncy press)", on(cross, "b3") and not on(wire, "b3")),
        ("wireframe on (clean press)", on(cross, "b4") and on(wire, "b4")),
    ]
    # Before any press (b0): each point's crosshair in its own colour (overlay.hpp's
    # aid_colour::kCrosshair, P1..P5; either channel order, as vfb may swap red and blue).
    # Four arms around an open centre: the middle of the extent of its pixels is the point.
    b3 = shots["b0"][oy:oy + 480, ox:ox + 640].astype(np.int32)
    offsets = []
    for i, (u, v_) in enumerate(truths[0]["points_px"]):
        rgb = np.array(CROSSHAIR_RGB[i])
        mask = (b3 == rgb).all(axis=2) | (b3 == rgb[::-1]).all(axis=2)
        x0, y0 = int(round(u)), int(round(v_))
        x_lo, y_lo = max(0, x0 - 70), max(0, y0 - 70)
        ys, xs = np.nonzero(mask[y_lo:y0 + 71, x_lo:x0 + 71])
        if len(xs) == 0:
            offsets.append(float("inf"))
            continue
        cx, cy = (xs.min() + xs.max()) / 2 + x_lo, (ys.min() + ys.max()) / 2 + y_lo
        offsets.append(math.hypot(cx - u, cy - v_))
    worst = max(offsets)
    v.report(worst <= 2.0, "service_crosshairs", "crosshairs P1..P5 centred on the truth points within "
             + ", ".join(f"{o:.2f}" for o in offsets) + " px (bound 2 px)")
    # Goal set and saved, tracking off and on: from the goal file and the log's states.
    goal_path = os.path.join(out, "goal-saved.toml")
    goal_ok = False
    if os.path.exists(goal_path):
        import tomllib
        try:
            with open(goal_path, "rb") as f:
                goal = tomllib.load(f)
            dt, dr = pose_error(goal["T_camera_target"], truths[0]["T_camera_target"])
            goal_ok = dt <= MAX_TRANSLATION_MM and dr <= MAX_ROTATION_DEG
            v.info("service_goal", f"saved goal '{goal.get('name')}' is {dt:.3f} mm {dr:.3f} deg from the pose fed")
        except (OSError, ValueError, KeyError, TypeError) as e:
            v.info("service_goal", f"saved goal unreadable: {e}")
    else:
        v.info("service_goal", "no goal file after set + save")
    toggles.append(("goal set and saved (bouncy, clean)", goal_ok))
    tracking_ok = False
    tw = os.path.join(out, "tracking_windows.txt")
    if os.path.exists(tw):
        with open(tw) as f:
            a, b, c = (line_at(int(x)) for x in f.read().split())
        off_states = {e.get("state") for e in log[a:b][-5:]}
        on_states = {e.get("state") for e in log[b:c][-5:]}
        tracking_ok = off_states == {"not_tracking"} and "track" in on_states
        v.info("service_tracking", f"states after 'tracking off': {sorted(map(str, off_states))}, after 'on': "
               f"{sorted(map(str, on_states))}")
    toggles.append(("tracking off (bouncy) and on (clean)", tracking_ok))
    sent = 0
    if os.path.exists(os.path.join(out, "presses.txt")):
        with open(os.path.join(out, "presses.txt")) as f:
            sent = sum(1 for _ in f)
    seen = sum(1 for _, ok in toggles[:4] if ok) + (2 if goal_ok else 0) + (2 if tracking_ok else 0)
    for name, ok in toggles:
        v.info("service_buttons", f"{name}: {'seen' if ok else 'NOT seen'}")
    # One command per press, bouncy or not: teleaid logs each command it applies ("panel: ...")
    # and, at debug level, every raw GPIO edge with the kernel's timestamp. The edges are judged
    # by this file's own copy of the debounce rule, so a VM too slow to bounce within the
    # debounce time is told apart from a debounce defect.
    commands, edges = 0, {}
    if os.path.exists(os.path.join(out, "run.log")):
        with open(os.path.join(out, "run.log"), errors="replace") as f:
            for l in f:
                if " panel: " in l:
                    commands += 1
                m = EDGE_LINE.search(l)
                if m:
                    edges.setdefault(m.group(1), []).append((int(m.group(3)), m.group(2) == "active"))
    sent_edges = 2 * (sent - BOUNCY_PRESSES) + 10 * BOUNCY_PRESSES
    seen_edges = sum(len(e) for e in edges.values())
    # gpio-sim raises its edge interrupts through irq_sim's irq_work: under TCG two pulls 2 ms apart
    # can land before the work runs and come out as one edge. So a bounce edge may be missing, at
    # most one per bouncy press; every press must still be seen (service_buttons, service_debounce).
    coalesced = sent_edges - seen_edges
    v.report(0 <= coalesced <= BOUNCY_PRESSES and seen == sent, "service_edges",
             f"GPIO edges seen/sent {seen_edges}/{sent_edges} (kernel timestamps, logged by teleaid"
             + (f"; {coalesced} bounce edge(s) coalesced by gpio-sim under emulation)" if coalesced else ")"))
    by_rule = sum(debounced_presses(e, DEBOUNCE_MS * 1_000_000) for e in edges.values())
    widest = max((b - a for e in edges.values() for (a, _), (b, _) in zip(e, e[1:]) if b - a < 100_000_000),
                 default=0)
    detail = (f"{commands} commands logged by teleaid for {sent} presses ({BOUNCY_PRESSES} bouncy: 5 edges on "
              f"press and on release, widest bounce gap {widest / 1e6:.1f} ms, debounce {DEBOUNCE_MS} ms); "
              f"the debounce rule on the kernel's edge times gives {by_rule}")
    v.report(commands == by_rule and (widest >= DEBOUNCE_MS * 1_000_000 or commands == sent),
             "service_debounce", detail)
    v.report(seen == sent == PRESSES, "service_buttons", f"presses seen/sent {seen}/{sent} through gpio-sim")

    before, after = load_screen(out, "before"), load_screen(out, "after")
    if before is not None and after is not None:
        v.info("service_stop", "screen contents at exit " + ("restored" if (before == after).all() else "NOT restored"))
    # Display kept alive while the camera was away: the screen is not blank.
    unplugged = load_screen(out, "unplugged")
    if unplugged is not None:
        v.info("service_replug", f"screen while unplugged: {int(coloured(unplugged).sum())} overlay pixels, "
               f"{int((unplugged.max(axis=2) > 0).sum())} lit")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--truth", required=True)
    ap.add_argument("--poses", type=int, required=True)
    ap.add_argument("--have-run", type=int, default=0)
    ap.add_argument("--frames", required=True, help="the raw frames fed to vivid (p*.raw)")
    ap.add_argument("--console", help="the VM's console log")
    args = ap.parse_args()

    v = Verdicts()
    steps_path = os.path.join(args.out, "steps.txt")
    steps = {}
    # The steps as the VM wrote them to its disk; if it never got there (killed by the timeout),
    # as it printed them on the console.
    lines = []
    if os.path.exists(steps_path):
        with open(steps_path) as f:
            lines = f.read().splitlines()
    elif args.console and os.path.exists(args.console):
        with open(args.console, errors="replace") as f:
            lines = [l[5:].rstrip("\r") for l in f.read().splitlines() if l.startswith("STEP ")]
        v.info("results", "the VM's disk holds no results: steps as printed on its console")
    for line in lines:
        parts = line.split(" ", 2)
        if len(parts) >= 2:
            steps[parts[0]] = (parts[1], parts[2] if len(parts) > 2 else "")
    required = ["modules", "devices", "loop_bytes", "fb_readback", "gpio_tools"]
    if args.have_run:
        required += ["direct_capture", "service_start", "service_replug", "service_stop"]
    for name, (status, detail) in steps.items():
        if status == "INFO" and name in ("service_pose", "service_buttons"):
            continue  # judged below from what the VM recorded
        if status == "INFO":
            v.info(name, detail)
        else:
            v.report(status == "PASS", name, detail)
    for name in required:
        if name not in steps:
            v.report(False, name, "step did not run (the VM stopped early: see the console log)")
    if "loop_bytes" in steps:
        check_loop_poses(v, args.out, args.truth, args.poses)
    if args.have_run and "service_start" in steps:
        check_service(v, args.out, args.truth, args.poses, args.frames)
    return 1 if v.failed else 0


if __name__ == "__main__":
    sys.exit(main())
