#!/usr/bin/env python3
"""Judges what the test VM wrote under /out (tests/vm/vm-init.sh) against the rendered truth.

Prints one verdict line per step, "PASS name: detail" or "FAIL name: detail", and exits 1 if any
step failed or a required step is missing.
"""
import argparse
import json
import math
import os
import sys

# Pose agreement on the looped frames: the frames come back byte for byte, so this is the detector's
# own accuracy on these renders (a few tenths of a mm and degree); the bound catches a wrong frame,
# size, stride or pixel format on the V4L2 path, which moves the pose by far more.
MAX_TRANSLATION_MM = 2.0
MAX_ROTATION_DEG = 1.0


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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--truth", required=True)
    ap.add_argument("--poses", type=int, required=True)
    ap.add_argument("--have-run", type=int, default=0)
    args = ap.parse_args()

    v = Verdicts()
    steps_path = os.path.join(args.out, "steps.txt")
    steps = {}
    if os.path.exists(steps_path):
        with open(steps_path) as f:
            for line in f:
                parts = line.rstrip("\n").split(" ", 2)
                if len(parts) >= 2:
                    steps[parts[0]] = (parts[1], parts[2] if len(parts) > 2 else "")
    required = ["modules", "devices", "loop_bytes", "fb_readback", "gpio_tools"]
    if args.have_run:
        required += ["service_start", "service_pose", "service_screen", "service_buttons", "service_replug",
                     "service_stop"]
    for name, (status, detail) in steps.items():
        if status == "INFO":
            v.info(name, detail)
        else:
            v.report(status == "PASS", name, detail)
    for name in required:
        if name not in steps:
            v.report(False, name, "step did not run (the VM stopped early?)")
    if "loop_bytes" in steps:
        check_loop_poses(v, args.out, args.truth, args.poses)
    return 1 if v.failed else 0


if __name__ == "__main__":
    sys.exit(main())
