//! Bipartite part matching (paper Eq. 2): each missing part is assigned one distinct
//! candidate by Kuhn–Munkres (`fit_data::assignment`, from `pathfinding`) over a Chamfer cost; matched candidates get
//! label 1 in L_c and carry the pose losses, all others 0.
//!
//! As in DETR, which the paper follows, the cost looks at the current prediction: it is the
//! Chamfer distance between the missing part at its ground-truth pose and the candidate at its
//! *predicted* pose, and only candidates that can be the part (same shape, same geometric
//! class: `Candidate::correct`) are eligible. So when several identical legs are in the
//! toolkit, the one the model already places nearest the missing leg is the one supervised,
//! instead of an arbitrary one, and each missing part gets a different candidate. Clouds are
//! compared on their first `points` points (the stored clouds are in farthest-point order, so
//! a prefix is itself a farthest-point subsample).

use rayon::prelude::*;

use fit_data::assignment::hungarian_min;
use fit_data::batch::Batch;
use fit_data::chamfer::chamfer_small;
use fit_data::geometry::Pose;

/// [`match_batch`] with the poses of a model output.
pub fn match_output(batch: &Batch, out: &crate::FitOutput, points: usize) -> Vec<Vec<usize>> {
    let poses = crate::input::host_values(out.poses.clone());
    match_batch(batch, &poses, points)
}

/// Cost of an ineligible pairing: far above any Chamfer distance of normalised shapes, so
/// Kuhn–Munkres only uses one when a missing part has no eligible candidate left.
const INELIGIBLE: f64 = 1e3;

/// Per sample of the batch, the candidate slot matched to each real missing slot (in order).
/// `poses` are the predicted poses, row-major `[B, C, 7]`.
pub fn match_batch(batch: &Batch, poses: &[f32], points: usize) -> Vec<Vec<usize>> {
    let (n, c, k) = (batch.points, batch.max_candidates, batch.max_missing);
    let p = points.clamp(1, n.max(1));
    let cloud = |buf: &[f32], slot: usize| -> Vec<fit_data::Point> {
        (0..p)
            .map(|j| {
                let o = (slot * n + j) * 3;
                [buf[o], buf[o + 1], buf[o + 2]]
            })
            .collect()
    };
    let pose = |buf: &[f32], slot: usize| Pose::from_array(&buf[slot * 7..slot * 7 + 7]);
    (0..batch.size)
        .into_par_iter()
        .map(|b| {
            let missing: Vec<usize> = (0..k)
                .filter(|&i| batch.missing_mask[b * k + i] > 0.5)
                .collect();
            let cands: Vec<usize> = (0..c)
                .filter(|&j| batch.cand_mask[b * c + j] > 0.5)
                .collect();
            if missing.is_empty() || cands.len() < missing.len() {
                return Vec::new();
            }
            let placed: Vec<Vec<fit_data::Point>> = cands
                .iter()
                .map(|&j| pose(poses, b * c + j).apply(&cloud(&batch.cand_points, b * c + j)))
                .collect();
            let cost: Vec<Vec<f64>> = missing
                .iter()
                .map(|&i| {
                    let truth = pose(&batch.missing_poses, b * k + i)
                        .apply(&cloud(&batch.missing_points, b * k + i));
                    let class = batch.missing_class[b * k + i];
                    cands
                        .iter()
                        .zip(&placed)
                        .map(|(&j, pl)| {
                            let eligible = batch.cand_correct[b * c + j] > 0.5
                                && batch.cand_class[b * c + j] == class;
                            if eligible {
                                chamfer_small(&truth, pl)
                            } else {
                                INELIGIBLE
                            }
                        })
                        .collect()
                })
                .collect();
            hungarian_min(&cost)
                .into_iter()
                .map(|col| cands[col])
                .collect()
        })
        .collect()
}
