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
//!
//! The per-part terms are averaged over the real missing parts of the batch (the paper sums
//! over the k parts; averaging keeps the scale independent of k), the shape terms over the
//! samples. A weight of 0 switches a term off (it is then not computed).

use burn::prelude::*;
use burn::tensor::TensorData;
use serde::{Deserialize, Serialize};

use fit_data::batch::Batch;

use crate::chamfer::chamfer_nn;
use crate::fit::FitOutput;
use crate::geometry::{apply_pose, mirror, normalize_quaternion, quaternion_to_matrix, rotate};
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

impl LossConfig {
    /// Computes the loss for a batch. `matches[b][i]` is the candidate slot matched to the
    /// `i`-th real missing part of sample `b` (from [`crate::matcher::match_batch`]).
    pub fn forward(&self, out: &FitOutput, batch: &Batch, matches: &[Vec<usize>]) -> FitLoss {
        let device = out.logits.device();
        let (b, g, c, k, n) = (
            batch.size,
            batch.max_given,
            batch.max_candidates,
            batch.max_missing,
            batch.points,
        );

        // Labels and the gather index of each missing slot's matched candidate.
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
        if self.labels == Labels::AllCorrect {
            labels.clone_from(&batch.cand_correct);
        }
        let n_missing: f32 = w_missing.iter().sum::<f32>().max(1.0);
        let zero = || Tensor::<1>::zeros([1], &device);
        let mut total = zero();
        let mut terms = LossTerms::default();

        if self.classification > 0.0 {
            let l = bce_with_logits(
                out.logits.clone(),
                float(&labels, [b, c], &device),
                float(&batch.cand_mask, [b, c], &device),
            );
            terms.classification = scalar(&l);
            total = total + l.mul_scalar(self.classification);
        }

        let need_pose = self.translation > 0.0
            || self.rotation > 0.0
            || self.shape > 0.0
            || self.symmetry > 0.0;
        if need_pose {
            let idx = Tensor::<1, Int>::from_data(TensorData::new(index.clone(), [b * k]), &device);
            let pred = out.poses.clone().reshape([b * c, 7]).select(0, idx); // [B·K, 7]
            let gt = float(&batch.missing_poses, [b * k, 7], &device);
            let w = float(&w_missing, [b * k], &device);
            // The matched candidates' clouds, gathered on the host: only B·K clouds go to the device.
            let matched: Vec<f32> = index
                .iter()
                .flat_map(|&i| &batch.cand_points[i as usize * n * 3..(i as usize + 1) * n * 3])
                .copied()
                .collect();
            let cand_pts = float(&matched, [b * k, n, 3], &device);

            if self.translation > 0.0 {
                let dt = (pred.clone().slice([0..b * k, 0..3])
                    - gt.clone().slice([0..b * k, 0..3]))
                .square()
                .sum_dim(1)
                .reshape([b * k]);
                let l = (dt * w.clone()).sum().div_scalar(n_missing);
                terms.translation = scalar(&l);
                total = total + l.mul_scalar(self.translation);
            }
            if self.rotation > 0.0 {
                let r_pred = quaternion_to_matrix(normalize_quaternion(
                    pred.clone().slice([0..b * k, 3..7]),
                ));
                let r_gt =
                    quaternion_to_matrix(normalize_quaternion(gt.clone().slice([0..b * k, 3..7])));
                // Nearest neighbours by k-d tree here too: the dense [B·K, n, n] matrix and its
                // backward were ~7 % of a paper-sized step.
                let all = vec![true; b * k * n];
                let cd = chamfer_nn(
                    rotate(cand_pts.clone(), r_pred),
                    &all,
                    rotate(cand_pts.clone(), r_gt),
                    &all,
                );
                let l = (cd * w).sum().div_scalar(n_missing);
                terms.rotation = scalar(&l);
                total = total + l.mul_scalar(self.rotation);
            }
            if self.shape > 0.0 || self.symmetry > 0.0 {
                let given = float(&batch.given_points, [b, g * n, 3], &device);
                let placed = apply_pose(cand_pts, pred).reshape([b, k * n, 3]);
                let completed = Tensor::cat(vec![given.clone(), placed], 1);
                let valid: Vec<bool> = (0..b)
                    .flat_map(|bi| {
                        let gv = (0..g).flat_map(move |i| {
                            std::iter::repeat_n(batch.given_mask[bi * g + i] > 0.5, n)
                        });
                        let mv = (0..k).flat_map(move |i| {
                            std::iter::repeat_n(batch.missing_mask[bi * k + i] > 0.5, n)
                        });
                        gv.chain(mv).collect::<Vec<_>>()
                    })
                    .collect();
                let bs = b as f64;
                if self.shape > 0.0 {
                    let truth =
                        apply_pose(float(&batch.missing_points, [b * k, n, 3], &device), gt)
                            .reshape([b, k * n, 3]);
                    let truth = Tensor::cat(vec![given, truth], 1);
                    let l = chamfer_nn(completed.clone(), &valid, truth, &valid)
                        .sum()
                        .div_scalar(bs);
                    terms.shape = scalar(&l);
                    total = total + l.mul_scalar(self.shape);
                }
                if self.symmetry > 0.0 {
                    let mirrored =
                        mirror(completed.clone(), float(&batch.sym_plane, [b, 4], &device));
                    let l = chamfer_nn(completed, &valid, mirrored, &valid)
                        .sum()
                        .div_scalar(bs);
                    terms.symmetry = scalar(&l);
                    total = total + l.mul_scalar(self.symmetry);
                }
            }
        }
        terms.total = scalar(&total);
        FitLoss { total, terms }
    }
}
