//! The training objective (paper Eq. 4–9):
//! `L = λ_c L_c + λ_t L_t + λ_r L_r + λ_s L_s + λ_sym L_sym`.
//!
//! - **L_c** (Eq. 4): binary cross-entropy of every real candidate's score against its label
//!   (1 for the candidates bipartite matching assigns to the missing parts, else 0; or, for the
//!   Table 6 ablation, 1 for every correct candidate). Mean over real candidates.
//! - **L_t** (Eq. 6): squared L2 between the matched candidates' predicted translations and the
//!   missing parts' ground truth.
//! - **L_r** (Eq. 7): Chamfer between the matched candidate's points rotated by the predicted
//!   and by the ground-truth rotation.
//! - **L_s** (Eq. 8): Chamfer between the completed assembly (given parts at ground truth +
//!   matched candidates at predicted poses) and the ground-truth assembly.
//! - **L_sym** (Eq. 5): Chamfer between the completed assembly and its mirror image across the
//!   shape's ground-truth symmetry plane.
//! - **L_rank** (beyond the paper, weight 0 by default): a listwise cross-entropy per missing
//!   part — the softmax over the sample's real candidates, the other matched and the other
//!   correct candidates (copies of a missing part) left out, against the candidate matched to
//!   that part. Selection is a ranking (the k best
//!   candidates are taken); BCE scores each candidate alone, so most of its gradient goes to
//!   the many easy negatives, where the softmax concentrates it on the positive and the
//!   negatives that outscore it (docs/training.md, section 9).
//! - **L_R** (beyond the paper, weight 0 by default): squared Frobenius distance between the
//!   matched candidate's predicted and true rotation matrices. L_r is a Chamfer of the rotated
//!   clouds, blind to the 180° flips of a symmetric part (a leg upside down has the same
//!   cloud), but those flips move the part's contact points and fail CA (docs/training.md,
//!   section 12). Canonical frames of symmetric parts follow a fixed sign convention
//!   (`fit_data::canonical`), so the right flip is learnable.
//!
//! The per-part terms are averaged over the real missing parts of the batch (the paper sums
//! over the k parts; averaging keeps the scale independent of k), the shape terms over the
//! samples. A weight of 0 switches a term off (it is then not computed).

use burn::prelude::*;
use burn::tensor::TensorData;
use serde::{Deserialize, Serialize};

use fit_data::batch::Batch;

use crate::chamfer::{chamfer_nn, chamfer_nn_mirror, chamfer_nn_sharing};
use crate::fit::FitOutput;
use crate::geometry::{apply_pose, normalize_quaternion, quaternion_to_matrix, rotate};
use crate::input::float;

/// How candidates are labelled for L_c (paper Table 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Labels {
    /// Bipartite part matching: one candidate per missing part.
    Bipartite,
    /// Every correct candidate (same shape and class as a missing part) labelled 1; the pose
    /// losses still use the matched candidates.
    AllCorrect,
}

/// Loss weights and switches (`[loss]` table of a config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LossConfig {
    /// λ_c.
    pub classification: f64,
    /// λ_t.
    pub translation: f64,
    /// λ_r.
    pub rotation: f64,
    /// λ_s.
    pub shape: f64,
    /// λ_sym.
    pub symmetry: f64,
    /// λ_rank, the listwise selection term (0: the paper's objective).
    pub ranking: f64,
    /// λ_R, the rotation-matrix term (0: the paper's objective).
    pub rotation_matrix: f64,
    /// Candidate labels for L_c.
    pub labels: Labels,
    /// Points per cloud in the matching cost (a farthest-point prefix).
    pub match_points: usize,
}

impl Default for LossConfig {
    fn default() -> Self {
        // The paper does not give its λ; these balance the terms' magnitudes on normalised
        // shapes (BCE ~0.1–0.7, squared translations and Chamfer distances ~1e-3–1e-2).
        LossConfig {
            classification: 1.0,
            translation: 10.0,
            rotation: 10.0,
            shape: 10.0,
            symmetry: 1.0,
            ranking: 0.0,
            rotation_matrix: 0.0,
            labels: Labels::Bipartite,
            match_points: 256,
        }
    }
}

/// The terms of one evaluation of the loss, as numbers (for logging).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LossTerms {
    /// Weighted total.
    pub total: f64,
    /// L_c.
    pub classification: f64,
    /// L_t.
    pub translation: f64,
    /// L_r.
    pub rotation: f64,
    /// L_s.
    pub shape: f64,
    /// L_sym.
    pub symmetry: f64,
    /// L_rank.
    #[serde(default)]
    pub ranking: f64,
    /// L_R.
    #[serde(default)]
    pub rotation_matrix: f64,
}

/// The loss as a tensor (to call `backward` on) and its terms.
#[derive(Debug, Clone)]
pub struct FitLoss {
    /// `[1]` weighted total.
    pub total: Tensor<1>,
    /// Its terms.
    pub terms: LossTerms,
}

fn scalar(t: &Tensor<1>) -> f64 {
    t.clone()
        .into_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .map_or(f64::NAN, |v| v[0] as f64)
}

/// Numerically stable BCE with logits: `max(z, 0) − z·y + log(1 + e^−|z|)`.
///
/// # Shapes
/// - logits, labels, weights: `[B, C]` → `[1]` (weighted mean)
pub fn bce_with_logits(logits: Tensor<2>, labels: Tensor<2>, weights: Tensor<2>) -> Tensor<1> {
    let per = logits.clone().clamp_min(0.0) - logits.clone() * labels
        + logits.abs().neg().exp().add_scalar(1.0).log();
    let total = weights.clone().sum().clamp_min(1e-12);
    (per * weights).sum() / total
}

/// Listwise cross-entropy: for every row `r` with weight `w[r] > 0`, `−log softmax(z_r)[t_r]`
/// over the entries with `allowed[r, ·] = 1`, where `z_r` is row `batch_of[r]` of `logits`.
/// Weighted mean over the rows.
///
/// # Shapes
/// - logits: `[B, C]`; allowed: `[R, C]` (0/1); target: `[R]` (candidate index in its row);
///   batch_of: `[R]` (row of `logits`); w: `[R]` → `[1]`
pub fn listwise_cross_entropy(
    logits: Tensor<2>,
    allowed: Tensor<2>,
    target: Tensor<1, Int>,
    batch_of: Tensor<1, Int>,
    w: Tensor<1>,
) -> Tensor<1> {
    let r = target.dims()[0];
    let rows = logits.select(0, batch_of);
    // Left-out entries at −1e9: their exp underflows to 0 after the max is taken off.
    let masked = rows.clone() * allowed.clone() + (allowed.neg().add_scalar(1.0)).mul_scalar(-1e9);
    let max = masked.clone().max_dim(1).detach();
    let lse = (masked - max.clone()).exp().sum_dim(1).log() + max;
    let picked = rows.gather(1, target.reshape([r, 1]));
    let per = (lse - picked).reshape([r]);
    let total = w.clone().sum().clamp_min(1e-12);
    (per * w).sum() / total
}

/// The matched candidates of a batch, gathered once for the pose terms.
struct Matched {
    /// `[B·K, 7]` predicted poses of the matched candidates.
    pred: Tensor<2>,
    /// `[B·K, 7]` the missing parts' ground-truth poses.
    gt: Tensor<2>,
    /// `[B·K]` 1 for a real missing slot.
    w: Tensor<1>,
    /// `[B·K, n, 3]` the matched candidates' canonical clouds.
    cand_pts: Tensor<3>,
    /// Real missing parts in the batch (at least 1).
    n_missing: f32,
}

/// Which candidate each missing slot is matched to, and the labels of L_c.
struct Assignment {
    /// `[B·C]` 1 for a matched candidate.
    labels: Vec<f32>,
    /// `[B·K]` flat candidate index of each missing slot (a real candidate for padding).
    index: Vec<i64>,
    /// `[B·K]` 1 for a real missing slot.
    w_missing: Vec<f32>,
}

fn assignment(batch: &Batch, matches: &[Vec<usize>]) -> Assignment {
    let (b, c, k) = (batch.size, batch.max_candidates, batch.max_missing);
    let mut labels = vec![0.0f32; b * c];
    let mut index = vec![0i64; b * k];
    let mut w_missing = vec![0.0f32; b * k];
    for (bi, m) in matches.iter().enumerate() {
        let real: Vec<usize> = (0..k)
            .filter(|&i| batch.missing_mask[bi * k + i] > 0.5)
            .collect();
        for (slot, &cand) in real.iter().zip(m) {
            labels[bi * c + cand] = 1.0;
            index[bi * k + slot] = (bi * c + cand) as i64;
            w_missing[bi * k + slot] = 1.0;
        }
        for i in 0..k {
            if w_missing[bi * k + i] == 0.0 {
                index[bi * k + i] = (bi * c) as i64;
            }
        }
    }
    Assignment {
        labels,
        index,
        w_missing,
    }
}

fn gather_matched(out: &FitOutput, batch: &Batch, a: &Assignment) -> Matched {
    let device = out.logits.device();
    let (b, c, k, n) = (
        batch.size,
        batch.max_candidates,
        batch.max_missing,
        batch.points,
    );
    let idx = Tensor::<1, Int>::from_data(TensorData::new(a.index.clone(), [b * k]), &device);
    let pred = out.poses.clone().reshape([b * c, 7]).select(0, idx);
    let gt = float(&batch.missing_poses, [b * k, 7], &device);
    let w = float(&a.w_missing, [b * k], &device);
    // The matched candidates' clouds, gathered on the host: only B·K clouds go to the device.
    let matched: Vec<f32> = a
        .index
        .iter()
        .flat_map(|&i| &batch.cand_points[i as usize * n * 3..(i as usize + 1) * n * 3])
        .copied()
        .collect();
    Matched {
        pred,
        gt,
        w,
        cand_pts: float(&matched, [b * k, n, 3], &device),
        n_missing: a.w_missing.iter().sum::<f32>().max(1.0),
    }
}

/// L_c (Eq. 4): BCE of every real candidate's score against its label.
fn loss_labels(out: &FitOutput, batch: &Batch, labels: &[f32]) -> Tensor<1> {
    let device = out.logits.device();
    let (b, c) = (batch.size, batch.max_candidates);
    bce_with_logits(
        out.logits.clone(),
        float(labels, [b, c], &device),
        float(&batch.cand_mask, [b, c], &device),
    )
}

/// L_rank: [`listwise_cross_entropy`] per real missing slot against its matched candidate,
/// over the sample's real candidates minus the other matched and the other correct ones.
fn loss_ranking(out: &FitOutput, batch: &Batch, a: &Assignment) -> Tensor<1> {
    let device = out.logits.device();
    let (b, c, k) = (batch.size, batch.max_candidates, batch.max_missing);
    let mut allowed = vec![0.0f32; b * k * c];
    let mut target = vec![0i64; b * k];
    let mut batch_of = vec![0i64; b * k];
    for bi in 0..b {
        for s in 0..k {
            let r = bi * k + s;
            batch_of[r] = bi as i64;
            let own = a.index[r] as usize - bi * c;
            target[r] = own as i64;
            for j in 0..c {
                // Interchangeable copies (correct but not matched) are left out too: they
                // have the same cloud as the matched one, so no score can rank them below it.
                let positive = a.labels[bi * c + j] > 0.5 || batch.cand_correct[bi * c + j] > 0.5;
                let other_positive = positive && j != own;
                if batch.cand_mask[bi * c + j] > 0.5 && !other_positive {
                    allowed[r * c + j] = 1.0;
                }
            }
        }
    }
    let int = |v: Vec<i64>| Tensor::<1, Int>::from_data(TensorData::new(v, [b * k]), &device);
    listwise_cross_entropy(
        out.logits.clone(),
        float(&allowed, [b * k, c], &device),
        int(target),
        int(batch_of),
        float(&a.w_missing, [b * k], &device),
    )
}

/// L_t (Eq. 6): squared L2 of the matched candidates' translations, mean over missing parts.
fn loss_translation(m: &Matched) -> Tensor<1> {
    let bk = m.pred.dims()[0];
    let dt = (m.pred.clone().slice([0..bk, 0..3]) - m.gt.clone().slice([0..bk, 0..3]))
        .square()
        .sum_dim(1)
        .reshape([bk]);
    (dt * m.w.clone()).sum().div_scalar(m.n_missing)
}

/// The matched candidates' predicted and true rotation matrices, `[B·K, 3, 3]` each.
fn rotations(m: &Matched) -> (Tensor<3>, Tensor<3>) {
    let bk = m.pred.dims()[0];
    let matrix = |pose: &Tensor<2>| {
        quaternion_to_matrix(normalize_quaternion(pose.clone().slice([0..bk, 3..7])))
    };
    (matrix(&m.pred), matrix(&m.gt))
}

/// L_r (Eq. 7): Chamfer of the candidate's points under the predicted and true rotations.
fn loss_rotation(m: &Matched) -> Tensor<1> {
    let [bk, n, _] = m.cand_pts.dims();
    let (r_pred, r_gt) = rotations(m);
    // Nearest neighbours by k-d tree here too: the dense [B·K, n, n] matrix and its backward
    // were ~7 % of a paper-sized step.
    let all = vec![true; bk * n];
    let cd = chamfer_nn(
        rotate(m.cand_pts.clone(), r_pred),
        &all,
        rotate(m.cand_pts.clone(), r_gt),
        &all,
    );
    (cd * m.w.clone()).sum().div_scalar(m.n_missing)
}

/// L_R: squared Frobenius distance of the matched candidates' predicted and true rotation
/// matrices (8 for a half-turn), mean over missing parts.
fn loss_rotation_matrix(m: &Matched) -> Tensor<1> {
    let bk = m.pred.dims()[0];
    let (r_pred, r_gt) = rotations(m);
    let d = (r_pred - r_gt)
        .square()
        .reshape([bk, 9])
        .sum_dim(1)
        .reshape([bk]);
    (d * m.w.clone()).sum().div_scalar(m.n_missing)
}

/// The completed assemblies (given parts at ground truth + matched candidates at their
/// predicted poses), `[B, (G + K)·n, 3]`, the given parts alone, and the mask of real points.
fn completed(m: &Matched, batch: &Batch) -> (Tensor<3>, Tensor<3>, Vec<bool>) {
    let device = m.pred.device();
    let (b, g, k, n) = (batch.size, batch.max_given, batch.max_missing, batch.points);
    let given = float(&batch.given_points, [b, g * n, 3], &device);
    let placed = apply_pose(m.cand_pts.clone(), m.pred.clone()).reshape([b, k * n, 3]);
    let completed = Tensor::cat(vec![given.clone(), placed], 1);
    let valid: Vec<bool> = (0..b)
        .flat_map(|bi| {
            let gv = (0..g)
                .flat_map(move |i| std::iter::repeat_n(batch.given_mask[bi * g + i] > 0.5, n));
            let mv = (0..k)
                .flat_map(move |i| std::iter::repeat_n(batch.missing_mask[bi * k + i] > 0.5, n));
            gv.chain(mv).collect::<Vec<_>>()
        })
        .collect();
    (completed, given, valid)
}

/// L_s (Eq. 8): Chamfer between the completed and the ground-truth assembly, mean over samples.
fn loss_shape(
    m: &Matched,
    batch: &Batch,
    completed: Tensor<3>,
    given: Tensor<3>,
    valid: &[bool],
) -> Tensor<1> {
    let (b, k, n) = (batch.size, batch.max_missing, batch.points);
    let device = m.pred.device();
    let truth = apply_pose(
        float(&batch.missing_points, [b * k, n, 3], &device),
        m.gt.clone(),
    )
    .reshape([b, k * n, 3]);
    let truth = Tensor::cat(vec![given, truth], 1);
    // The given parts are the same points in both assemblies (their first `g·n` points).
    let (gn, row) = (batch.max_given * n, (batch.max_given + k) * n);
    let common: Vec<bool> = valid
        .chunks(row.max(1))
        .flat_map(|row| row.iter().enumerate().map(|(i, &v)| v && i < gn))
        .collect();
    chamfer_nn_sharing(completed, valid, truth, valid, Some(&common))
        .sum()
        .div_scalar(b as f64)
}

/// L_sym (Eq. 5): Chamfer between the completed assembly and its mirror image across the
/// shape's ground-truth symmetry plane, mean over samples.
fn loss_symmetry(batch: &Batch, completed: Tensor<3>, valid: &[bool]) -> Tensor<1> {
    let device = completed.device();
    let b = batch.size;
    let planes = float(&batch.sym_plane, [b, 4], &device);
    chamfer_nn_mirror(completed, valid, planes)
        .sum()
        .div_scalar(b as f64)
}

impl LossConfig {
    /// Computes the loss for a batch. `matches[b][i]` is the candidate slot matched to the
    /// `i`-th real missing part of sample `b` (from [`crate::matcher::match_batch`]): the
    /// weighted sum of `loss_labels`, `loss_ranking`, `loss_translation`,
    /// `loss_rotation`, `loss_shape` and `loss_symmetry`, each computed only when its weight is positive.
    pub fn forward(&self, out: &FitOutput, batch: &Batch, matches: &[Vec<usize>]) -> FitLoss {
        let device = out.logits.device();
        let mut a = assignment(batch, matches);
        if self.labels == Labels::AllCorrect {
            a.labels.clone_from(&batch.cand_correct);
        }
        let mut total = Tensor::<1>::zeros([1], &device);
        let mut terms = LossTerms::default();
        let mut add = |weight: f64, l: Tensor<1>, slot: &mut f64| {
            *slot = scalar(&l);
            total = total.clone() + l.mul_scalar(weight);
        };
        if self.classification > 0.0 {
            add(
                self.classification,
                loss_labels(out, batch, &a.labels),
                &mut terms.classification,
            );
        }
        if self.ranking > 0.0 {
            add(
                self.ranking,
                loss_ranking(out, batch, &a),
                &mut terms.ranking,
            );
        }
        let need_pose = self.translation > 0.0
            || self.rotation > 0.0
            || self.rotation_matrix > 0.0
            || self.shape > 0.0
            || self.symmetry > 0.0;
        if need_pose {
            let m = gather_matched(out, batch, &a);
            if self.translation > 0.0 {
                add(
                    self.translation,
                    loss_translation(&m),
                    &mut terms.translation,
                );
            }
            if self.rotation > 0.0 {
                add(self.rotation, loss_rotation(&m), &mut terms.rotation);
            }
            if self.rotation_matrix > 0.0 {
                add(
                    self.rotation_matrix,
                    loss_rotation_matrix(&m),
                    &mut terms.rotation_matrix,
                );
            }
            if self.shape > 0.0 || self.symmetry > 0.0 {
                let (done, given, valid) = completed(&m, batch);
                if self.shape > 0.0 {
                    let l = loss_shape(&m, batch, done.clone(), given, &valid);
                    add(self.shape, l, &mut terms.shape);
                }
                if self.symmetry > 0.0 {
                    add(
                        self.symmetry,
                        loss_symmetry(batch, done, &valid),
                        &mut terms.symmetry,
                    );
                }
            }
        }
        terms.total = scalar(&total);
        FitLoss { total, terms }
    }
}
