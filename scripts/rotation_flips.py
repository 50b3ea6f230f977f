#!/usr/bin/env python3
"""Why CA fails where PA succeeds: the rotation error of the parts placed within PA's threshold.

    scripts/rotation_flips.py PREP DUMP.jsonl

DUMP is `fit-eval --k 1 --dump-predictions` output, PREP the prepared folder it read (its split
folders hold SHAPE.npz with the true poses). For the k = 1 samples whose added part is within
PA's Chamfer threshold (metrics.pa = 1) and that have contact pairs, it splits them by whether
every contact pair is within CA's threshold (metrics.ca = 1) and prints the geodesic angle
between the predicted and the true rotation in each group. A part that is symmetric under a
half-turn has the same cloud upside down, so PA (and the Chamfer rotation loss L_r) cannot
tell the flip, while its contact points, stored in the part's canonical frame, move.
"""
import json
import sys
from pathlib import Path

import numpy as np


def angle_deg(q1, q2):
    c = abs(float(np.dot(q1, q2)) / (np.linalg.norm(q1) * np.linalg.norm(q2)))
    return float(np.degrees(2.0 * np.arccos(min(1.0, c))))


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    prep, dump = Path(sys.argv[1]), Path(sys.argv[2])
    shapes = {}
    right, wrong = [], []
    for line in dump.read_text().splitlines():
        r = json.loads(line)
        m = r["metrics"]
        if r["k"] != 1 or m["pa"] != 1.0 or m.get("ca") is None:
            continue
        sid = r["shape"]
        if sid not in shapes:
            files = list(prep.glob(f"*/{sid}.npz"))
            if not files:
                print(f"rotation_flips.py: {prep}: no {sid}.npz in any split", file=sys.stderr)
                return 1
            shapes[sid] = np.load(files[0])["part_poses"]
        truth = shapes[sid][r["missing"][0]]
        a = angle_deg(np.array(r["poses"][0][3:]), truth[3:])
        (right if m["ca"] >= 0.999 else wrong).append(a)
    n = len(right) + len(wrong)
    if n == 0:
        print("no k = 1 sample placed within PA's threshold with contact pairs")
        return 0
    print(f"placed within PA's threshold, with contact pairs: {n}")
    for name, xs in (("every contact right (CA = 1)", right), ("a contact wrong (CA < 1)", wrong)):
        xs = np.array(xs)
        if len(xs) == 0:
            print(f"  {name}: none")
            continue
        print(
            f"  {name}: {len(xs)} ({100 * len(xs) / n:.1f} %), rotation error median "
            f"{np.median(xs):.0f} deg, over 90 deg for {100 * np.mean(xs > 90):.0f} %"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
