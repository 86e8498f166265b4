#!/usr/bin/python3
"""Scores a per-frame log of the synthetic camera against the truth in it: a `teleaid replay`
log, or a `teleaid evaluate --trajectory` log (which adds speed_px, ring_px, depth_mm, t_err_mm,
r_err_deg per frame, and is then also scored per speed band and ring size).

usage: scripts/score_replay.py LOG.jsonl
Prints one JSON object. Definitions (on frames with all five rings fully visible):
  correct  a pose with translation error <= max(2 mm, 1% of the depth) and rotation error <= 1 deg
  wrong    any pose that is not correct (on any frame)
  gross    a pose off by more than 50 mm or 5 deg
Also: re-acquisition delays (frames from the first fully visible frame after an absence to the
first pose), the vision time per state and the latency percentiles.
"""
import json
import math
import sys


def pct(values, p):
    if not values:
        return None
    v = sorted(values)
    return round(v[min(len(v) - 1, int(p * (len(v) - 1) + 0.5))], 2)


def errors(line):
    if "t_err_mm" in line:
        return line["t_err_mm"], line["r_err_deg"]
    T, G = line["T_camera_target"], line["truth_T_camera_target"]
    t = math.dist([T[i][3] for i in range(3)], [G[i][3] for i in range(3)])
    # angle of R_T^T R_G
    tr = sum(T[k][i] * G[k][i] for i in range(3) for k in range(3))
    a = math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1.0) / 2.0))))
    return t, a


def depth_of(line):
    if "depth_mm" in line:
        return line["depth_mm"]
    G = line.get("truth_T_camera_target")
    return G[2][3] if G else 0.0


def is_correct(line):
    t, a = errors(line)
    return t <= max(2.0, 0.01 * depth_of(line)) and a <= 1.0


def is_gross(line):
    t, a = errors(line)
    return t > 50.0 or a > 5.0


def has_truth(line):
    return "t_err_mm" in line or "truth_T_camera_target" in line


def summary(lines):
    visible = [l for l in lines if l.get("truth_rings_visible") == 5]
    found = [l for l in lines if l["found"] and has_truth(l)]
    correct = [l for l in visible if l["found"] and has_truth(l) and is_correct(l)]
    return {
        "visible": len(visible),
        "detected": sum(1 for l in visible if l["found"]),
        "correct": len(correct),
        "correct_fraction": round(len(correct) / len(visible), 4) if visible else None,
        "wrong": sum(1 for l in found if not is_correct(l)),
        "gross": sum(1 for l in found if is_gross(l)),
    }


def banded(lines, key, edges):
    out = {}
    for lo, hi in zip(edges, edges[1:]):
        sel = [l for l in lines if key in l and lo <= l[key] < hi]
        if sel:
            out[f"{lo}-{hi}"] = summary(sel)
    return out


def main():
    lines = [json.loads(l) for l in open(sys.argv[1])]
    errs = [errors(l) for l in lines if l["found"] and has_truth(l)]
    # Re-acquisition: frames from the first fully visible frame after an absence to the first pose.
    delays, waiting, since = [], False, 0
    for l in lines:
        vis = l.get("truth_rings_visible") == 5
        if not vis:
            waiting, since = True, 0
            continue
        if waiting:
            if l["found"]:
                delays.append(since)
                waiting = False
            else:
                since += 1
    by_state = {}
    for l in lines:
        by_state.setdefault(l["state"], []).append(l["process_us"])
    out = {"frames": len(lines)}
    s = summary(lines)
    out.update({
        "visible_frames": s["visible"],
        "correct_on_visible": s["correct"],
        "correct_fraction": s["correct_fraction"],
        "wrong_poses": s["wrong"],
        "gross_poses": s["gross"],
    })
    if any("speed_px" in l for l in lines):
        out["by_speed_px_per_frame"] = banded(lines, "speed_px", [0, 15, 30, 45, 60, 80, 120])
        out["by_ring_minor_px"] = banded(lines, "ring_px", [0, 7, 10, 12, 20, 40, 80, 1000])
    out.update({
        "reacquire_delay_frames": {"count": len(delays), "max": max(delays) if delays else None},
        "translation_err_mm": {"p50": pct([e[0] for e in errs], 0.5), "p95": pct([e[0] for e in errs], 0.95)},
        "rotation_err_deg": {"p50": pct([e[1] for e in errs], 0.5), "p95": pct([e[1] for e in errs], 0.95)},
        "process_us": {s: {"n": len(v), "p50": pct(v, 0.5), "p99": pct(v, 0.99)} for s, v in by_state.items()},
        "latency_us": {"p50": pct([l["latency_us"] for l in lines], 0.5),
                       "p99": pct([l["latency_us"] for l in lines], 0.99)},
    })
    print(json.dumps(out))


if __name__ == "__main__":
    main()
