//! Minimum-cost assignment (Kuhn–Munkres, from `pathfinding`), shared by the training matcher
//! (`fit_model::matcher`, paper Eq. 2) and the evaluation's pairing of selected candidates with
//! missing parts (`fit_train::eval::metrics`), so neither depends on the other.

use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;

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
