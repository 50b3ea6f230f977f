//! Bipartite part matching (paper Eq. 2): each missing part is assigned one distinct
//! candidate by Kuhn–Munkres (from `pathfinding`) over a Chamfer cost; matched candidates get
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

use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use rayon::prelude::*;

use fit_data::batch::Batch;
use fit_data::chamfer::chamfer_dense;
use fit_data::geometry::Pose;

/// Costs are scaled to integers for Kuhn–Munkres (which needs an exact, ordered weight type).
const COST_SCALE: f64 = 1e9;

/// Minimum-cost assignment of every row to a distinct column (`rows ≤ columns`): returns the
/// column of each row. Ties go to the assignment Kuhn–Munkres finds first (deterministic).
pub fn hungarian_min(cost: &[Vec<f64>]) -> Vec<usize> {
    if cost.is_empty() {
        return Vec::new();
    }
    let cols = cost[0].len();
    assert!(
        cost.len() <= cols,
        "more rows ({}) than columns ({cols})",
        cost.len()
    );
    let m = Matrix::from_rows(cost.iter().map(|r| {
        r.iter()
            .map(|c| (c * COST_SCALE).round() as i64)
            .collect::<Vec<_>>()
    }))
    .expect("rectangular cost matrix");
    kuhn_munkres_min(&m).1
}

/// [`match_batch`] with the poses of a model output.
pub fn match_output(batch: &Batch, out: &crate::FitOutput, points: usize) -> Vec<Vec<usize>> {
    let poses: Vec<f32> = out
        .poses
        .clone()
        .detach()
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .expect("float poses");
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
                                chamfer_dense(&truth, pl)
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn brute_force(cost: &[Vec<f64>]) -> f64 {
        fn go(cost: &[Vec<f64>], row: usize, used: &mut Vec<bool>) -> f64 {
            if row == cost.len() {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for c in 0..cost[0].len() {
                if !used[c] {
                    used[c] = true;
                    best = best.min(cost[row][c] + go(cost, row + 1, used));
                    used[c] = false;
                }
            }
            best
        }
        go(cost, 0, &mut vec![false; cost[0].len()])
    }

    #[test]
    fn hungarian_equals_permutation_search() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..200 {
            let rows = rng.random_range(1..=5);
            let cols = rng.random_range(rows..=7);
            let cost: Vec<Vec<f64>> = (0..rows)
                .map(|_| (0..cols).map(|_| rng.random::<f64>()).collect())
                .collect();
            let a = hungarian_min(&cost);
            let mut distinct = a.clone();
            distinct.sort();
            distinct.dedup();
            assert_eq!(distinct.len(), rows, "trial {trial}: columns reused");
            let total: f64 = a.iter().enumerate().map(|(r, &c)| cost[r][c]).sum();
            assert!((total - brute_force(&cost)).abs() < 1e-6, "trial {trial}");
        }
    }
}
