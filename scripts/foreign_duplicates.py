#!/usr/bin/env python3
"""How often the blended toolkit holds a foreign copy of the missing part, and the MA ceiling
that sets for any selector that sees only geometry.

    scripts/foreign_duplicates.py PREP DUMP.jsonl [--tau 1e-4]

DUMP is `fit-eval --k 1 --toolkit blended --dump-predictions DUMP.jsonl` (any model: only the
samples' toolkits are read, and which candidate was picked). A foreign candidate (a part of
another shape) is a *duplicate* of the missing part when their canonical clouds are within
Chamfer TAU (the convention of `docs/metrics.md`: squared distances, mean per direction,
summed), taking the best of the four proper PCA axis flips. The default TAU = 1e-4 sits above
the resampling noise of identical parts: a missing part against an identical sibling of its own
shape measures 3e-5 to 8e-5 (10th to 90th percentile) on the procedural chairs. Prints the
share of samples with a duplicate, the expected MA of a selector that picks uniformly among the
candidates it cannot tell from the missing part (the right ones and the duplicates), and how
many of the dump's foreign picks were duplicates.
"""
import argparse
import json
from pathlib import Path

import numpy as np

FLIPS = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64)


def chamfer_best_flip(x, y):
    ys = y[None] * FLIPS[:, None, :]
    d = ((x[None, :, None, :] - ys[:, None, :, :]) ** 2).sum(-1)
    return float((d.min(2).mean(1) + d.min(1).mean(1)).min())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("prep")
    ap.add_argument("dump")
    ap.add_argument("--tau", type=float, default=1e-4)
    a = ap.parse_args()
    shapes, dist = {}, {}

    def shape(s):
        if s not in shapes:
            for split in ("test", "val", "train"):
                f = Path(a.prep) / split / f"{s}.npz"
                if f.exists():
                    z = np.load(f)
                    shapes[s] = (z["part_pcs"].astype(np.float64), z["geo_part_ids"])
                    break
            else:
                raise SystemExit(f"{a.prep}: no prepared shape {s} in test, val or train")
        return shapes[s]

    n = with_dup = picked_foreign = picked_dup = 0
    ceiling = 0.0
    for line in open(a.dump):
        rec = json.loads(line)
        if rec["toolkit_kind"] != "blended" or rec["k"] != 1:
            continue
        n += 1
        pcs, geo = shape(rec["shape"])
        m = rec["missing"][0]
        right = dups = 0
        dup_keys = set()
        for c in rec["toolkit"]:
            if c["shape"] == rec["shape"]:
                right += int(geo[c["part"]] == geo[m])
                continue
            # Parts of one geometric class are copies: one distance serves them all.
            fpcs, fgeo = shape(c["shape"])
            key = (rec["shape"], int(geo[m]), c["shape"], int(fgeo[c["part"]]))
            if key not in dist:
                dist[key] = chamfer_best_flip(pcs[m], fpcs[c["part"]])
            if dist[key] < a.tau:
                dups += 1
                dup_keys.add((c["shape"], c["part"]))
        with_dup += dups > 0
        ceiling += right / (right + dups) if right + dups else 0.0
        pick = rec["toolkit"][rec["selected"][0]]
        if pick["shape"] != rec["shape"]:
            picked_foreign += 1
            picked_dup += (pick["shape"], pick["part"]) in dup_keys
    if n == 0:
        raise SystemExit(f"{a.dump}: no blended k = 1 sample")
    print(f"{n} blended k = 1 samples, tau {a.tau:g}")
    share = 100 * with_dup / n
    print(f"samples with a foreign duplicate of the missing part: {with_dup} ({share:.1f} %)")
    print(f"MA ceiling of a geometry-only selector: {100 * ceiling / n:.2f} %")
    print(f"foreign picks: {picked_foreign} ({100 * picked_foreign / n:.1f} % of the samples), "
          f"of them duplicates: {picked_dup}")


if __name__ == "__main__":
    main()
