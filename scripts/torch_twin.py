#!/usr/bin/env python3
"""PyTorch twin of the FiT train step that `fit-train --bench-step` times.

Same architecture, sizes and loss terms as crates/fit-model, written the way a PyTorch user
would, so the two can be compared on one machine:

- PointNet 3→64→128→256 (shared per-point MLP + max pool), learned inter/intra-class
  embeddings (2 × 16) concatenated → width 288;
- 3 post-norm encoder layers over the given parts with pose concatenation at every layer's
  input and at the memory ([x ; pose] → Linear back to 288), 8 heads, feed-forward 1024, GELU,
  dropout 0.1 (Burn's defaults);
- 3 post-norm decoder layers (self-attention among the candidates, cross-attention to the
  memory, feed-forward);
- score and pose MLPs 288→256→256→{1, 7}, the raw quaternion offset by the identity and
  normalised;
- prediction-aware bipartite matching (Chamfer of 256-point prefixes of the placed candidate
  and the true missing part, ineligible pairs at cost 1e3, Hungarian by scipy);
- L_c (masked mean BCE with logits), L_t, L_r (Chamfer of the matched candidate rotated by the
  predicted and by the true rotation), L_s (Chamfer of the completed and the true assembly) and
  L_sym (Chamfer of the completed assembly and its mirror image), weighted 1/10/10/10/1;
- one AdamW step (lr 1e-4, PyTorch's defaults otherwise).

Sizes: batch 8, 10 given parts + 1 missing, a toolkit of 30 (the missing part, 9 given parts,
20 parts of other assemblies), 1000 points a part. Clouds are random: the cost does not depend
on their content.

Chamfer forms (`--chamfer`):
- dense: the pairwise squared-distance matrix and its minima, differentiated through, the
  obvious way (≈ 11 000² entries per assembly for L_s and L_sym);
- tiled: nearest neighbours found in row tiles under no_grad, then the neighbours gathered and
  the distances recomputed with autograd — the same value and gradient without the matrix in
  the graph.

Prints one JSON line with the keys of `fit-train --bench-step`.
"""

import argparse
import json
import os
import resource
import statistics
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment

D_POINT = 256
POS = 16
D = D_POINT + 2 * POS  # 288
HEADS = 8
FF = 1024
DROPOUT = 0.1
LAYERS = 3
HIDDEN = 256
MAX_INDEX = 64
INELIGIBLE = 1e3
MATCH_POINTS = 256
WEIGHTS = dict(c=1.0, t=10.0, r=10.0, s=10.0, sym=1.0)
# Peak RSS once torch is imported (its libraries alone), so the step's own memory can be told apart.
IMPORT_RSS_MB = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)


class PointNet(nn.Module):
    def __init__(self, widths=(64, 128, 256)):
        super().__init__()
        dims = (3,) + tuple(widths)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(dims[:-1], dims[1:]))

    def forward(self, pts):  # [B, P, n, 3] -> [B, P, d]
        b, p, n, _ = pts.shape
        x = pts.reshape(b * p * n, 3)
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i + 1 < len(self.layers):
                x = F.relu(x)
        return x.view(b * p, n, -1).amax(1).view(b, p, -1)


class Positions(nn.Module):
    def __init__(self):
        super().__init__()
        self.inter = nn.Embedding(MAX_INDEX, POS)
        self.intra = nn.Embedding(MAX_INDEX, POS)
        nn.init.normal_(self.inter.weight, 0.0, 0.5)
        nn.init.normal_(self.intra.weight, 0.0, 0.5)

    def forward(self, inter, intra):
        return torch.cat([self.inter(inter.clamp(0, MAX_INDEX - 1)), self.intra(intra.clamp(0, MAX_INDEX - 1))], -1)


def ffn():
    return nn.Sequential(nn.Linear(D, FF), nn.GELU(), nn.Dropout(DROPOUT), nn.Linear(FF, D))


class EncoderLayer(nn.Module):
    def __init__(self):
        super().__init__()
        self.pose_in = nn.Linear(D + 7, D)
        self.attn = nn.MultiheadAttention(D, HEADS, dropout=DROPOUT, batch_first=True)
        self.norm1, self.norm2 = nn.LayerNorm(D), nn.LayerNorm(D)
        self.ffn = ffn()
        self.drop = nn.Dropout(DROPOUT)

    def forward(self, x, pose, pad):
        x = self.pose_in(torch.cat([x, pose], -1))
        a = self.attn(x, x, x, key_padding_mask=pad, need_weights=False)[0]
        x = self.norm1(x + self.drop(a))
        return self.norm2(x + self.drop(self.ffn(x)))


class DecoderLayer(nn.Module):
    def __init__(self):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(D, HEADS, dropout=DROPOUT, batch_first=True)
        self.cross_attn = nn.MultiheadAttention(D, HEADS, dropout=DROPOUT, batch_first=True)
        self.norm1, self.norm2, self.norm3 = nn.LayerNorm(D), nn.LayerNorm(D), nn.LayerNorm(D)
        self.ffn = ffn()
        self.drop = nn.Dropout(DROPOUT)

    def forward(self, q, q_pad, mem, mem_pad):
        a = self.self_attn(q, q, q, key_padding_mask=q_pad, need_weights=False)[0]
        q = self.norm1(q + self.drop(a))
        a = self.cross_attn(q, mem, mem, key_padding_mask=mem_pad, need_weights=False)[0]
        q = self.norm2(q + self.drop(a))
        return self.norm3(q + self.drop(self.ffn(q)))


def mlp3(out):
    return nn.Sequential(nn.Linear(D, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, out))


class Fit(nn.Module):
    def __init__(self):
        super().__init__()
        self.pointnet = PointNet()
        self.positions = Positions()
        self.encoder = nn.ModuleList(EncoderLayer() for _ in range(LAYERS))
        self.memory_pose = nn.Linear(D + 7, D)
        self.decoder = nn.ModuleList(DecoderLayer() for _ in range(LAYERS))
        self.score_head = mlp3(1)
        self.pose_head = mlp3(7)

    def features(self, pts, inter, intra):
        return torch.cat([self.pointnet(pts), self.positions(inter, intra)], -1)

    def forward(self, batch):
        x = self.features(batch["given_points"], batch["given_inter"], batch["given_intra"])
        for layer in self.encoder:
            x = layer(x, batch["given_poses"], batch["given_pad"])
        mem = self.memory_pose(torch.cat([x, batch["given_poses"]], -1))
        q = self.features(batch["cand_points"], batch["cand_inter"], batch["cand_intra"])
        for layer in self.decoder:
            q = layer(q, batch["cand_pad"], mem, batch["given_pad"])
        logits = self.score_head(q).squeeze(-1)
        raw = self.pose_head(q)
        quat = F.normalize(raw[..., 3:] + raw.new_tensor([1.0, 0.0, 0.0, 0.0]), dim=-1, eps=1e-8)
        return logits, torch.cat([raw[..., :3], quat], -1)


# ---- geometry ------------------------------------------------------------------------------

def quat_to_matrix(q):  # [N, 4] unit (w, x, y, z) -> [N, 3, 3]
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ], -1).view(-1, 3, 3)


def apply_pose(pts, pose):  # [N, P, 3], [N, 7]
    r = quat_to_matrix(F.normalize(pose[:, 3:], dim=-1, eps=1e-8))
    return pts @ r.transpose(1, 2) + pose[:, None, :3]


def mirror(pts, plane):  # [B, P, 3], [B, 4]
    n, d = plane[:, None, :3], plane[:, None, 3:]
    return pts - 2 * ((pts * n).sum(-1, keepdim=True) + d) * n


# ---- Chamfer -------------------------------------------------------------------------------

def sq_dist(a, b):  # [N, P, 3], [N, Q, 3] -> [N, P, Q]
    return (a.square().sum(-1, keepdim=True) + b.square().sum(-1)[:, None, :] - 2 * a @ b.transpose(1, 2)).clamp_min(0)


def chamfer_dense(a, b):  # -> [N]
    d = sq_dist(a, b)
    return d.min(2).values.mean(1) + d.min(1).values.mean(1)


def nearest(a, b, tile=512):  # index of each a-point's nearest b-point, no graph
    with torch.no_grad():
        return torch.cat([sq_dist(a[:, i:i + tile], b).argmin(2) for i in range(0, a.shape[1], tile)], 1)


def one_way(a, b):
    idx = nearest(a, b)
    nn_pts = torch.gather(b, 1, idx[..., None].expand(-1, -1, 3))
    return (a - nn_pts).square().sum(-1).mean(1)


def chamfer_tiled(a, b):  # same value and gradient as chamfer_dense
    return one_way(a, b) + one_way(b, a)


# ---- data, matching, loss ------------------------------------------------------------------

def make_batch(b, n, gen):
    g, c = 10, 30
    rnd = lambda *s: torch.rand(*s, generator=gen)
    scale = torch.tensor([1.0, 0.3, 0.1])
    classes = torch.tensor([0, 0, 0, 0, 1, 2, 3, 3, 4, 5, 5])
    cand_class = torch.cat([classes[:1], classes[1:10], torch.randint(0, 6, (20,), generator=gen)]).repeat(b, 1)
    correct = torch.zeros(b, c)
    correct[:, 0] = 1.0
    correct[:, 1:10] = (classes[1:10] == classes[0]).float()
    quat = lambda *s: F.normalize(rnd(*s, 4), dim=-1)
    pose = lambda *s: torch.cat([rnd(*s, 3) - 0.5, quat(*s)], -1)
    return dict(
        given_points=(rnd(b, g, n, 3) - 0.5) * scale, given_poses=pose(b, g),
        given_inter=classes[1:].repeat(b, 1), given_intra=torch.zeros(b, g, dtype=torch.long),
        given_pad=torch.zeros(b, g, dtype=torch.bool),
        cand_points=(rnd(b, c, n, 3) - 0.5) * scale, cand_inter=cand_class,
        cand_intra=torch.zeros(b, c, dtype=torch.long), cand_pad=torch.zeros(b, c, dtype=torch.bool),
        cand_correct=correct, cand_class=cand_class,
        missing_points=(rnd(b, 1, n, 3) - 0.5) * scale, missing_poses=pose(b, 1), missing_class=classes[:1].repeat(b, 1),
        sym_plane=torch.tensor([[1.0, 0.0, 0.0, 0.0]]).repeat(b, 1),
    )


def match(batch, poses, chamfer):
    """Per sample, the candidate matched to the (one) missing part."""
    with torch.no_grad():
        b, c = poses.shape[:2]
        p = min(MATCH_POINTS, batch["cand_points"].shape[2])
        placed = apply_pose(batch["cand_points"][:, :, :p].reshape(b * c, p, 3), poses.reshape(b * c, 7))
        truth = apply_pose(batch["missing_points"][:, 0, :p], batch["missing_poses"][:, 0])
        cost = chamfer(placed, truth.repeat_interleave(c, 0)).view(b, 1, c)
        eligible = (batch["cand_correct"] > 0.5) & (batch["cand_class"] == batch["missing_class"])
        cost = torch.where(eligible[:, None, :], cost, torch.full_like(cost, INELIGIBLE)).numpy()
        return [int(linear_sum_assignment(cost[i])[1][0]) for i in range(b)]


def loss(batch, logits, poses, matches, chamfer):
    b, c = logits.shape
    idx = torch.tensor(matches)
    labels = torch.zeros(b, c)
    labels[torch.arange(b), idx] = 1.0
    l_c = F.binary_cross_entropy_with_logits(logits, labels)
    pred = poses[torch.arange(b), idx]  # [B, 7]
    gt = batch["missing_poses"][:, 0]
    cand = batch["cand_points"][torch.arange(b), idx]  # [B, n, 3]
    l_t = (pred[:, :3] - gt[:, :3]).square().sum(-1).mean()
    r_pred = quat_to_matrix(F.normalize(pred[:, 3:], dim=-1, eps=1e-8))
    r_gt = quat_to_matrix(F.normalize(gt[:, 3:], dim=-1, eps=1e-8))
    l_r = chamfer_dense(cand @ r_pred.transpose(1, 2), cand @ r_gt.transpose(1, 2)).mean()
    given = batch["given_points"]  # already in the assembly's frame, as in fit-data's batches
    given = given.reshape(b, -1, 3)
    completed = torch.cat([given, apply_pose(cand, pred)], 1)
    truth = torch.cat([given, apply_pose(batch["missing_points"][:, 0], gt)], 1)
    l_s = chamfer(completed, truth).mean()
    l_sym = chamfer(completed, mirror(completed, batch["sym_plane"])).mean()
    w = WEIGHTS
    return w["c"] * l_c + w["t"] * l_t + w["r"] * l_r + w["s"] * l_s + w["sym"] * l_sym


def check_chamfer_forms():
    """The two Chamfer forms agree in value and gradient (on small random clouds)."""
    gen = torch.Generator().manual_seed(1)
    a0, b0 = torch.rand(3, 500, 3, generator=gen), torch.rand(3, 700, 3, generator=gen)
    results = []
    for form in (chamfer_dense, chamfer_tiled):
        a, b = a0.clone().requires_grad_(), b0.clone().requires_grad_()
        v = form(a, b)
        v.sum().backward()
        results.append((v.detach(), a.grad, b.grad))
    for x, y in zip(*results):
        assert torch.allclose(x, y, rtol=1e-4, atol=1e-6), (x - y).abs().max()
    print("dense and tiled Chamfer agree in value and gradient")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--chamfer", choices=["dense", "tiled"], default="tiled")
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--check", action="store_true", help="only check that the two Chamfer forms agree")
    args = ap.parse_args()
    if args.check:
        return check_chamfer_forms()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    chamfer = chamfer_dense if args.chamfer == "dense" else chamfer_tiled
    model = Fit().train()
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    gen = torch.Generator().manual_seed(0)
    step_ms, fwd_ms = [], []
    for i in range(args.steps + 1):
        t0 = time.perf_counter()
        batch = make_batch(args.batch, args.points, gen)
        t1 = time.perf_counter()
        logits, poses = model(batch)
        matches = match(batch, poses.detach(), chamfer)
        total = loss(batch, logits, poses, matches, chamfer)
        t2 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        total.backward()
        opt.step()
        if i > 0:  # the first step is warm-up
            step_ms.append((time.perf_counter() - t0) * 1e3)
            fwd_ms.append((t2 - t1) * 1e3)
    print(json.dumps(dict(
        backend=f"torch-{torch.__version__} cpu ({args.chamfer} Chamfer, {args.threads} threads)",
        batch=args.batch, steps=args.steps,
        step_ms_median=round(statistics.median(step_ms), 1), forward_ms_median=round(statistics.median(fwd_ms), 1),
        peak_rss_mb=round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        loss=float(total.detach()),
        import_rss_mb=IMPORT_RSS_MB,
    )))


if __name__ == "__main__":
    main()
