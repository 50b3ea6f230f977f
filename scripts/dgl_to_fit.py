#!/usr/bin/env python3
"""Convert DGL's prepared PartNet files (Zhan et al. 2020) into fit-rs's prepared format.

DGL ships, per category and level, `shape_data/<id>_level3.npy` (a pickled dict with
`part_pcs` (P,1000,3), `part_poses` (P,7) [tx,ty,tz,qw,qx,qy,qz], `part_ids` (P),
`geo_part_ids` (P), `sym` (P,3)), `contact_points/pairs_with_contact_points_<id>_level3.npy`
((P,P,4) [flag,x,y,z]) and split lists `<Category>.<split>.npy` of shape ids.

This writes PREP/<split>/<id>.npz with the arrays fit-rs reads (`part_pcs`, `part_poses`,
`part_ids`, `geo_part_ids`, `contact_points`, `sym_plane`) and PREP/<split>/manifest.json.

DGL's data has no shape-level symmetry plane; this script searches one the same way
`fit-data prepare` does (candidates normal to the coordinate and principal axes through the
centroid, refined by pattern search) on the posed parts, and records its Chamfer residual.
Semantic labels are not in DGL's files: the class vocabulary is the distinct `part_ids`,
named `class_<id>`.

Usage:
    python3 scripts/dgl_to_fit.py --dgl DGL_ROOT --category chair --out PREP [--level 3]

Needs numpy (and scipy if present, for a faster nearest-neighbour search).
"""
import argparse
import json
import os
import sys
import tempfile

import numpy as np

FORMAT_VERSION = 2


def quat_to_matrix(q):
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def nearest_sq(a, b):
    try:
        from scipy.spatial import cKDTree
        d, _ = cKDTree(b).query(a)
        return d * d
    except ImportError:
        out = np.empty(len(a))
        for s in range(0, len(a), 512):
            d = ((a[s:s + 512, None, :] - b[None, :, :]) ** 2).sum(-1)
            out[s:s + 512] = d.min(1)
        return out


def mirror(points, n, d):
    return points - 2.0 * (points @ n + d)[:, None] * n[None, :]


def symmetry_plane(points):
    score = lambda n, d: 2.0 * nearest_sq(mirror(points, n, d), points).mean()
    c = points.mean(0)
    _, vecs = np.linalg.eigh(np.cov((points - c).T))
    cands = [np.eye(3)[i] for i in range(3)] + [vecs[:, i] for i in range(3)]
    best = min(((score(n, -n @ c), n, -n @ c) for n in cands), key=lambda t: t[0])
    extent = np.linalg.norm(points - c, axis=1).max()
    angle, shift = np.radians(4.0), 0.02 * max(extent, 1e-6)
    for _ in range(5):
        for _ in range(8):
            s0, n, d = best
            helper = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
            u = np.cross(n, helper); u /= np.linalg.norm(u)
            v = np.cross(n, u)
            moves = []
            for ax in (u, v):
                for a in (angle, -angle):
                    m = n * np.cos(a) + np.cross(ax, n) * np.sin(a)
                    moves.append((m / np.linalg.norm(m), d))
            moves += [(n, d + shift), (n, d - shift)]
            step = min(((score(m, e), m, e) for m, e in moves), key=lambda t: t[0])
            if step[0] < s0:
                best = step
            else:
                break
        angle *= 0.5
        shift *= 0.5
    s, n, d = best
    k = int(np.argmax(np.abs(n)))
    if n[k] < 0:
        n, d = -n, -d
    return np.array([n[0], n[1], n[2], d], dtype=np.float32), float(s)


def atomic_savez(path, **arrays):
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".tmp-", suffix=".npz")
    os.close(fd)
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def atomic_json(path, value):
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), prefix=".tmp-")
    with os.fdopen(fd, "w") as f:
        json.dump(value, f, indent=2)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dgl", required=True, help="DGL data root (with shape_data/ and contact_points/)")
    ap.add_argument("--category", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--level", default="3")
    ap.add_argument("--max-parts", type=int, default=20)
    args = ap.parse_args()
    cat = args.category.capitalize()
    shape_dir = os.path.join(args.dgl, "shape_data")
    contact_dir = os.path.join(args.dgl, "contact_points")
    vocab = set()
    splits = {}
    for split in ("train", "val", "test"):
        lst = os.path.join(args.dgl, f"{cat}.{split}.npy")
        if not os.path.isfile(lst):
            sys.exit(f"error: {lst}: split list missing")
        splits[split] = [str(int(i)) if np.issubdtype(type(i), np.number) else str(i) for i in np.load(lst, allow_pickle=True)]
    for split, ids in splits.items():
        out_dir = os.path.join(args.out, split)
        os.makedirs(out_dir, exist_ok=True)
        shapes, skipped, counts = [], [], {}

        def skip(sid, reason, detail):
            skipped.append({"id": sid, "reason": reason, "detail": detail})
            counts[reason] = counts.get(reason, 0) + 1

        for sid in ids:
            path = os.path.join(shape_dir, f"{sid}_level{args.level}.npy")
            try:
                d = np.load(path, allow_pickle=True).item()
                pcs = np.asarray(d["part_pcs"], dtype=np.float32)
                poses = np.asarray(d["part_poses"], dtype=np.float32)
                part_ids = np.asarray(d["part_ids"], dtype=np.int64)
                geo = np.asarray(d["geo_part_ids"], dtype=np.int64)
            except Exception as e:  # noqa: BLE001 - report and count any unreadable file
                skip(sid, "unreadable_json", f"{path}: {e}")
                continue
            p = pcs.shape[0]
            if p <= 1 or p > args.max_parts:
                skip(sid, "too_few_parts" if p <= 1 else "too_many_parts", f"{path}: {p} parts")
                continue
            if not (np.isfinite(pcs).all() and np.isfinite(poses).all()):
                skip(sid, "nan_mesh", f"{path}: NaN or infinite values")
                continue
            cpath = os.path.join(contact_dir, f"pairs_with_contact_points_{sid}_level{args.level}.npy")
            contacts = np.load(cpath).astype(np.float32) if os.path.isfile(cpath) else np.zeros((p, p, 4), np.float32)
            posed = np.concatenate([pcs[i] @ quat_to_matrix(poses[i, 3:]).T + poses[i, :3] for i in range(p)])
            sample = np.concatenate([pcs[i][: -(-2048 // p)] @ quat_to_matrix(poses[i, 3:]).T + poses[i, :3] for i in range(p)])
            plane, residual = symmetry_plane(sample)
            del posed
            vocab.update(int(x) for x in part_ids)
            atomic_savez(os.path.join(out_dir, f"{sid}.npz"), part_pcs=pcs, part_poses=poses, part_ids=part_ids,
                         geo_part_ids=geo, contact_points=contacts, sym_plane=plane)
            shapes.append({"id": sid, "file": f"{sid}.npz", "num_parts": int(p),
                           "labels": [f"class_{int(x)}" for x in part_ids], "sym_residual": residual})
        splits[split] = (shapes, skipped, counts)
    n_points = None
    for split, (shapes, skipped, counts) in splits.items():
        if shapes and n_points is None:
            n_points = int(np.load(os.path.join(args.out, split, shapes[0]["file"]))["part_pcs"].shape[1])
    max_id = max(vocab) if vocab else -1
    manifest_classes = [f"class_{i}" for i in range(max_id + 1)]
    for split, (shapes, skipped, counts) in splits.items():
        atomic_json(os.path.join(args.out, split, "manifest.json"), {
            "format_version": FORMAT_VERSION,
            "category": args.category.lower(),
            "split": split,
            "classes": manifest_classes,
            "normalisation": "as in DGL's prepared PartNet data",
            "settings": {"points_per_part": n_points or 1000, "dense_points": n_points or 1000,
                         "min_parts_exclusive": 1, "max_parts": args.max_parts, "contact_threshold": 0.0,
                         "equivalence_tolerance": 0.1,
                         # DGL's own geo_part_ids (label + box within 10 %) are kept: 0 says
                         # no Chamfer test decided them.
                         "equivalence_chamfer": 0.0, "seed": 0},
            "shapes": shapes,
            "skip_counts": counts,
            "skipped": skipped,
        })
        print(f"{split:>5}: {len(shapes)} converted, {len(skipped)} skipped")


if __name__ == "__main__":
    main()
