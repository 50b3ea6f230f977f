#!/usr/bin/env python3
"""Where selection goes wrong: classifies every k = 1 pick of `fit-eval --dump-predictions`.

    scripts/selection_errors.py PREP DUMP.jsonl [DUMP.jsonl ...]

PREP is the prepared folder the evaluation read (its split folders hold SHAPE.npz). For each
toolkit kind, the missing part is "grouped" when an identical part (same geometric class) is
among the shape's parts, else "unique"; the pick is "correct" (same shape, same class), "own"
(another part of the same shape), "foreign, same kind" (another shape's part with the missing
part's semantic label) or "foreign, other kind". With several dumps (one per seed) each cell
is the mean ± sample standard deviation over them, in % of the row's samples.
"""
import collections
import json
import statistics
import sys
from pathlib import Path

import numpy as np


def load(prep, cache, shape):
    if shape not in cache:
        for split in ("test", "val", "train"):
            f = Path(prep) / split / f"{shape}.npz"
            if f.exists():
                z = np.load(f)
                cache[shape] = (z["geo_part_ids"], z["part_ids"])
                break
        else:
            sys.exit(f"selection_errors.py: {shape}.npz not found under {prep}")
    return cache[shape]


def classify(prep, dump, cache):
    counts = collections.Counter()
    for n, line in enumerate(open(dump), 1):
        try:
            r = json.loads(line)
        except json.JSONDecodeError as e:
            sys.exit(f"selection_errors.py: {dump}:{n}: not a JSON line ({e})")
        if r["k"] != 1:
            continue
        geo, sem = load(prep, cache, r["shape"])
        m = r["missing"][0]
        row = (r["toolkit_kind"], "grouped" if (geo == geo[m]).sum() > 1 else "unique")
        pick = r["toolkit"][r["selected"][0]]
        if pick["shape"] == r["shape"]:
            out = "correct" if geo[pick["part"]] == geo[m] else "own"
        else:
            _, psem = load(prep, cache, pick["shape"])
            out = "foreign, same kind" if psem[pick["part"]] == sem[m] else "foreign, other kind"
        counts[(row, out)] += 1
    return counts


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    prep, dumps = sys.argv[1], sys.argv[2:]
    cache = {}
    per_dump = [classify(prep, d, cache) for d in dumps]
    outs = ["correct", "own", "foreign, same kind", "foreign, other kind"]
    rows = sorted({row for c in per_dump for (row, _) in c})
    print("| toolkit | missing part | samples | " + " | ".join(outs) + " |")
    print("|---|---|---|" + "---|" * len(outs))
    for row in rows:
        totals = [sum(c[(row, o)] for o in outs) for c in per_dump]
        cells = []
        for o in outs:
            v = [100 * c[(row, o)] / t for c, t in zip(per_dump, totals) if t]
            sd = f" ± {statistics.stdev(v):.1f}" if len(v) > 1 else ""
            cells.append(f"{statistics.mean(v):.1f}{sd}")
        print(f"| {row[0]} | {row[1]} | {totals[0]} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
