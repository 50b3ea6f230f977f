//! Chamfer distance on the CPU (no autodiff): used by preparation (symmetry residuals), the
//! matcher costs at evaluation and the metrics.
//!
//! Convention (DGL's): squared Euclidean distances, **mean** over the points of each cloud in
//! each direction, the two directions summed:
//! `d_c(X, Y) = mean_x min_y ‖x−y‖² + mean_y min_x ‖x−y‖²`.

use crate::geometry::{Point, dist2};
use crate::nn::NearestIndex;

/// Mean over `from` of the squared distance to the nearest point of `to` (one direction).
pub fn one_sided(from: &[Point], to: &NearestIndex) -> f64 {
    if from.is_empty() {
        return 0.0;
    }
    from.iter()
        .map(|p| to.nearest(p).map_or(0.0, |(_, d)| d as f64))
        .sum::<f64>()
        / from.len() as f64
}

/// Chamfer distance with k-d trees (O(N log N)).
pub fn chamfer(a: &[Point], b: &[Point]) -> f64 {
    chamfer_indexed(a, &NearestIndex::new(a), b, &NearestIndex::new(b))
}

/// Chamfer distance when both indexes are already built.
pub fn chamfer_indexed(a: &[Point], ia: &NearestIndex, b: &[Point], ib: &NearestIndex) -> f64 {
    one_sided(a, ib) + one_sided(b, ia)
}

/// `chamfer(shared ∪ a, shared ∪ b)` without searching from the shared points: each of them
/// finds itself in the other cloud at distance 0, so only `a` and `b` are searched, against the
/// shared points' index (built once by the caller) and the other side's own points. This is the
/// metrics' SCD, where the given parts are common to the completed and the true assembly.
pub fn chamfer_with_shared(shared: &NearestIndex, a: &[Point], b: &[Point]) -> f64 {
    let (ia, ib) = (NearestIndex::new(a), NearestIndex::new(b));
    let side = |from: &[Point], own: &NearestIndex| -> f64 {
        let n = shared.len() + from.len();
        if n == 0 {
            return 0.0;
        }
        let nearest =
            |index: &NearestIndex, p: &Point| index.nearest(p).map_or(f32::INFINITY, |(_, d)| d);
        let total: f64 = from
            .iter()
            .map(|p| {
                let d = nearest(shared, p).min(nearest(own, p));
                // An empty other cloud contributes nothing, as in `one_sided`.
                if d.is_finite() { d as f64 } else { 0.0 }
            })
            .sum();
        total / n as f64
    };
    side(a, &ib) + side(b, &ia)
}

/// Chamfer distance by the double loop (O(N·M)); the reference for tests and small clouds.
pub fn chamfer_dense(a: &[Point], b: &[Point]) -> f64 {
    let side = |x: &[Point], y: &[Point]| {
        if x.is_empty() {
            return 0.0;
        }
        x.iter()
            .map(|p| y.iter().map(|q| dist2(p, q)).fold(f32::INFINITY, f32::min) as f64)
            .sum::<f64>()
            / x.len() as f64
    };
    side(a, b) + side(b, a)
}

#[cfg(test)]
mod shared_tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn shared_points_give_the_same_distance_as_the_union() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut cloud = |n: usize| -> Vec<Point> {
            (0..n)
                .map(|_| [rng.random(), rng.random(), rng.random()])
                .collect()
        };
        for (ns, na, nb) in [
            (300, 40, 25),
            (0, 30, 30),
            (50, 0, 20),
            (80, 10, 0),
            (0, 0, 0),
        ] {
            let (shared, a, b) = (cloud(ns), cloud(na), cloud(nb));
            let union = |x: &[Point]| shared.iter().chain(x).copied().collect::<Vec<_>>();
            let want = chamfer_dense(&union(&a), &union(&b));
            let got = chamfer_with_shared(&NearestIndex::new(&shared), &a, &b);
            assert!((got - want).abs() < 1e-9, "{ns}/{na}/{nb}: {got} vs {want}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(n: usize, seed: u64) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect()
    }

    #[test]
    fn by_hand() {
        // X = {(0,0,0)}, Y = {(1,0,0), (0,2,0)}: X→Y = 1, Y→X = (1 + 4) / 2.
        let x = vec![[0.0, 0.0, 0.0]];
        let y = vec![[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        assert!((chamfer(&x, &y) - 3.5).abs() < 1e-9);
        assert!((chamfer_dense(&x, &y) - 3.5).abs() < 1e-9);
    }

    #[test]
    fn kd_tree_equals_double_loop_and_properties_hold() {
        let (a, b) = (cloud(300, 1), cloud(211, 2));
        let (fast, dense) = (chamfer(&a, &b), chamfer_dense(&a, &b));
        assert!((fast - dense).abs() < 1e-9, "{fast} vs {dense}");
        assert!((chamfer(&b, &a) - fast).abs() < 1e-12, "symmetric");
        assert_eq!(chamfer(&a, &a), 0.0);
        let mut shuffled = b.clone();
        shuffled.reverse();
        assert!(
            (chamfer(&a, &shuffled) - fast).abs() < 1e-12,
            "order invariant"
        );
    }
}
