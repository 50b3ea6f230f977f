//! Bipartite part matching (paper Eq. 2): each missing part is assigned the one candidate that
//! minimises the total Chamfer cost, with Kuhn–Munkres from `pathfinding`. Matched candidates
//! get label 1 in L_c and carry the pose losses; all others get 0.
//!
//! The cost is the Chamfer distance between the missing part's and the candidate's canonical
//! clouds, on the first `points` points of each (the clouds are stored in farthest-point order,
//! so a prefix is itself a farthest-point subsample): cheap, and exact zero for the missing
//! part's own copy in the toolkit.

use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use rayon::prelude::*;

use fit_data::batch::Batch;
use fit_data::chamfer::chamfer_dense;

/// Costs are scaled to integers for Kuhn–Munkres (which needs an exact, ordered weight type).
const COST_SCALE: f64 = 1e9;

/// Minimum-cost assignment of every row to a distinct column (`rows ≤ columns`): returns the
/// column of each row. Ties go to the assignment Kuhn–Munkres finds first (deterministic).
pub fn hungarian_min(cost: &[Vec<f64>]) -> Vec<usize> {
    if cost.is_empty() {
        return Vec::new();
    }
    let cols = cost[0].len();
    assert!(cost.len() <= cols, "more rows ({}) than columns ({cols})", cost.len());
    let m = Matrix::from_rows(cost.iter().map(|r| r.iter().map(|c| (c * COST_SCALE).round() as i64).collect::<Vec<_>>())).expect("rectangular cost matrix");
    kuhn_munkres_min(&m).1
}

/// Per sample of the batch, the candidate slot matched to each missing slot.
pub fn match_batch(batch: &Batch, points: usize) -> Vec<Vec<usize>> {
    let (n, c, k) = (batch.points, batch.max_candidates, batch.max_missing);
    let p = points.clamp(1, n.max(1));
    let cloud = |buf: &[f32], slot: usize| -> Vec<fit_data::Point> { (0..p).map(|j| { let o = (slot * n + j) * 3; [buf[o], buf[o + 1], buf[o + 2]] }).collect() };
    (0..batch.size)
        .into_par_iter()
        .map(|b| {
            let missing: Vec<usize> = (0..k).filter(|&i| batch.missing_mask[b * k + i] > 0.5).collect();
            let cands: Vec<usize> = (0..c).filter(|&j| batch.cand_mask[b * c + j] > 0.5).collect();
            if missing.is_empty() || cands.len() < missing.len() {
                return Vec::new();
            }
            let cand_clouds: Vec<_> = cands.iter().map(|&j| cloud(&batch.cand_points, b * c + j)).collect();
            let cost: Vec<Vec<f64>> = missing
                .iter()
                .map(|&i| {
                    let m = cloud(&batch.missing_points, b * k + i);
                    cand_clouds.iter().map(|cc| chamfer_dense(&m, cc)).collect()
                })
                .collect();
            hungarian_min(&cost).into_iter().map(|col| cands[col]).collect()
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
            let cost: Vec<Vec<f64>> = (0..rows).map(|_| (0..cols).map(|_| rng.random::<f64>()).collect()).collect();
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
