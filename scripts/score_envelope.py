#!/usr/bin/python3
"""Scores a `teleaid evaluate --envelope ... --log LOG.jsonl` log per ring size: how many scenes
with the target were found, found correct, found wrong, and off grossly, in bands of the rings'
smallest apparent diameter (the truth's ring_minor_px). The log holds the scenes with the
target; the negatives' count is in evaluate's own summary line.

usage: scripts/score_envelope.py LOG.jsonl
Prints one JSON object. Definitions:
  correct  every centre within 1.5 px of the truth's, rotation within 5 deg, translation within
           50 mm (the gross limits) -- the detector's own "wrong" is a centre more than 5 px off
  wrong    found, and not correct
  gross    rotation off by more than 5 deg or translation by more than 50 mm
"""
import json
import math
import sys

BANDS = [(0.0, 7.0), (7.0, 8.0), (8.0, 10.0), (10.0, 12.5), (12.5, 1e9)]


def rotation_deg(A, B):
    # angle of A^T B
    t = sum(A[i][j] * B[i][j] for i in range(3) for j in range(3))
    return math.degrees(math.acos(max(-1.0, min(1.0, (t - 1.0) / 2.0))))


def main(path):
    bands = {f"{lo:g}-{hi:g}" if hi < 1e9 else f"{lo:g}+": {"scenes": 0, "found": 0, "correct": 0, "wrong": 0,
                                                             "gross": 0} for lo, hi in BANDS}
    for line in open(path):
        d = json.loads(line)
        truth, result = d["truth"], d["result"]
        if not truth.get("expect_found"):
            continue
        size = min(truth["ring_minor_px"])
        key = next(k for k, (lo, hi) in zip(bands, BANDS) if lo <= size < hi)
        b = bands[key]
        b["scenes"] += 1
        if not result["found"]:
            continue
        b["found"] += 1
        centre = max(math.dist(p, q) for p, q in zip(result["points_px"], truth["points_px"]))
        T, G = result["T_camera_target"], truth["T_camera_target"]
        t_err = math.dist([T[i][3] for i in range(3)], [G[i][3] for i in range(3)])
        r_err = rotation_deg(T, G)
        gross = r_err > 5.0 or t_err > 50.0
        b["gross"] += gross
        if centre <= 1.5 and not gross:
            b["correct"] += 1
        else:
            b["wrong"] += 1
    total = {k: sum(b[k] for b in bands.values()) for k in ("scenes", "found", "correct", "wrong", "gross")}
    print(json.dumps({"by_ring_minor_px": bands, "all": total}))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
