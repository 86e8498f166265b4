#!/usr/bin/python3
"""Scores a `teleaid replay` log of the synthetic camera against the truth in it.

usage: scripts/score_replay.py LOG.jsonl
Prints one JSON object: frames, frames with all five rings visible, poses found on them, wrong
poses (rotation error >= 1 deg or translation error >= 5 mm), re-acquisition delays, and the
vision time per state and the latency (capture timestamp to end of vision) percentiles.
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
    T, G = line["T_camera_target"], line["truth_T_camera_target"]
    t = math.dist([T[i][3] for i in range(3)], [G[i][3] for i in range(3)])
    # angle of R_T^T R_G
    tr = sum(T[k][i] * G[k][i] for i in range(3) for k in range(3))
    a = math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1.0) / 2.0))))
    return t, a


def main():
    lines = [json.loads(l) for l in open(sys.argv[1])]
    visible = [l for l in lines if l.get("truth_rings_visible") == 5]
    found_visible = [l for l in visible if l["found"]]
    errs = [errors(l) for l in lines if l["found"] and "truth_T_camera_target" in l]
    good_visible = [l for l in found_visible if errors(l)[0] < 5.0 and errors(l)[1] < 1.0]
    wrong = sum(1 for t, a in errs if t >= 5.0 or a >= 1.0)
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
    out = {
        "frames": len(lines),
        "visible_frames": len(visible),
        "correct_on_visible": len(good_visible),
        "correct_fraction": round(len(good_visible) / len(visible), 4) if visible else None,
        "wrong_poses": wrong,
        "reacquire_delay_frames": {"count": len(delays), "max": max(delays) if delays else None},
        "translation_err_mm": {"p50": pct([e[0] for e in errs], 0.5), "p95": pct([e[0] for e in errs], 0.95)},
        "rotation_err_deg": {"p50": pct([e[1] for e in errs], 0.5), "p95": pct([e[1] for e in errs], 0.95)},
        "process_us": {s: {"n": len(v), "p50": pct(v, 0.5), "p99": pct(v, 0.99)} for s, v in by_state.items()},
        "latency_us": {"p50": pct([l["latency_us"] for l in lines], 0.5),
                       "p99": pct([l["latency_us"] for l in lines], 0.99)},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
