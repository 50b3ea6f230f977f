//! Chamfer distance on the CPU (no autodiff): one direction with a k-d tree for
//! preparation's symmetry search ([`one_sided`]), and for part-sized clouds the dense pass
//! [`nearest_both`] behind the training matcher's costs ([`chamfer_small`]) and every Chamfer
//! of the metrics.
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
/// shared points' index (built once by the caller) and the other side's own points. The
/// metrics' SCD (the given parts common to the completed and the true assembly) takes the
/// [`chamfers_with_shared_near`] form, the own sides' distances coming from [`nearest_both`].
pub fn chamfer_with_shared(shared: &NearestIndex, a: &[Point], b: &[Point]) -> f64 {
    let (ia, ib) = (NearestIndex::new(a), NearestIndex::new(b));
    let near = |from: &[Point], index: &NearestIndex| -> Vec<f32> {
        from.iter()
            .map(|p| index.nearest_dist2(p, f32::INFINITY))
            .collect()
    };
    let shared_near = |p: &Point, own: f32| shared.nearest_dist2(p, own);
    chamfers_with_shared_near(
        shared.len(),
        shared_near,
        a,
        &near(a, &ib),
        b,
        &near(b, &ia),
    )
    .0
}

/// [`chamfer_with_shared`] when each point's squared distance to the nearest of the other
/// side's own points is known: `a_near[i]` from `a[i]` to `b`, `b_near[j]` from `b[j]` to `a`
/// (`f32::INFINITY` when that side is empty), e.g. from [`nearest_both`] part by part. The
/// shared points (`shared_len` of them) are searched by `shared_near(p, own)`, which returns
/// `min(own, squared distance from p to the nearest shared point)` — a [`NearestIndex`] over
/// them, or [`crate::nn::PartsIndex::nearest_among`] when they are some parts of a shape.
/// Returns `(squared, unsquared)`: the Chamfer distance, and from the same nearest points the
/// Chamfer distance of unsquared distances (`mean ‖x − y‖` per direction, summed).
pub fn chamfers_with_shared_near(
    shared_len: usize,
    shared_near: impl Fn(&Point, f32) -> f32,
    a: &[Point],
    a_near: &[f32],
    b: &[Point],
    b_near: &[f32],
) -> (f64, f64) {
    let side = |from: &[Point], near: &[f32]| -> (f64, f64) {
        let n = shared_len + from.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let (sq, l1) = from
            .iter()
            .zip(near)
            .map(|(p, &own)| {
                let d = shared_near(p, own);
                // An empty other cloud contributes nothing, as in `one_sided`.
                if d.is_finite() {
                    (d as f64, (d as f64).sqrt())
                } else {
                    (0.0, 0.0)
                }
            })
            .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
        (sq / n as f64, l1 / n as f64)
    };
    let ((a2, a1), (b2, b1)) = (side(a, a_near), side(b, b_near));
    (a2 + b2, a1 + b1)
}

/// Per point of `a`, the squared distance to its nearest point of `b`, and per point of `b` to
/// its nearest of `a`: both directions of a Chamfer distance from one pass over the N·M pairs.
/// An empty other cloud gives `f32::INFINITY`.
///
/// For two part clouds (a few hundred points each) this is several times faster than two k-d
/// trees: no tree is built and the inner loop runs on SIMD lanes (`b` is laid out per
/// coordinate). The distances are [`dist2`]'s bit for bit and a minimum does not depend on the
/// order it is taken in, so every Chamfer built from them equals the k-d tree's exactly.
pub fn nearest_both(a: &[Point], b: &[Point]) -> (Vec<f32>, Vec<f32>) {
    const LANES: usize = 16;
    let split = b.len() - b.len() % LANES;
    let coord = |c: usize| -> Vec<f32> { b[..split].iter().map(|q| q[c]).collect() };
    let (bx, by, bz) = (coord(0), coord(1), coord(2));
    // Fixed-size chunks, so the lane loop has no bounds checks and compiles to SIMD.
    let (bx, by, bz) = (
        bx.as_chunks::<LANES>().0,
        by.as_chunks::<LANES>().0,
        bz.as_chunks::<LANES>().0,
    );
    let mut head = vec![[f32::INFINITY; LANES]; split / LANES];
    let mut tail = vec![f32::INFINITY; b.len() - split];
    let a_near = a
        .iter()
        .map(|p| {
            let mut lanes = [f32::INFINITY; LANES];
            for (((cx, cy), cz), near) in bx.iter().zip(by).zip(bz).zip(&mut head) {
                for l in 0..LANES {
                    let (dx, dy, dz) = (p[0] - cx[l], p[1] - cy[l], p[2] - cz[l]);
                    let d = dx * dx + dy * dy + dz * dz;
                    // `if` rather than `f32::min`: the compare-and-select vectorises.
                    lanes[l] = if d < lanes[l] { d } else { lanes[l] };
                    near[l] = if d < near[l] { d } else { near[l] };
                }
            }
            let mut best = lanes.into_iter().fold(f32::INFINITY, f32::min);
            for (q, near) in b[split..].iter().zip(&mut tail) {
                let d = dist2(p, q);
                best = best.min(d);
                *near = near.min(d);
            }
            best
        })
        .collect();
    let b_near = head.into_iter().flatten().chain(tail).collect();
    (a_near, b_near)
}

/// Mean of per-point nearest distances as [`one_sided`] takes it (an unmatched point, one with
/// no other cloud to reach, counts 0).
pub fn mean_nearest(near: &[f32]) -> f64 {
    if near.is_empty() {
        return 0.0;
    }
    near.iter()
        .map(|&d| if d.is_finite() { d as f64 } else { 0.0 })
        .sum::<f64>()
        / near.len() as f64
}

/// Chamfer distance from [`nearest_both`]: equal to [`chamfer`] and [`chamfer_dense`], faster
/// than either for part-sized clouds.
pub fn chamfer_small(a: &[Point], b: &[Point]) -> f64 {
    let (an, bn) = nearest_both(a, b);
    mean_nearest(&an) + mean_nearest(&bn)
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

    #[test]
    fn nearest_both_equals_the_double_loop_bit_for_bit() {
        // Sizes below, at and off a multiple of the 16 lanes, and empty sides.
        for (na, nb, seed) in [(300, 211, 3), (16, 32, 4), (5, 3, 5), (40, 0, 6), (0, 7, 7)] {
            let (a, b) = (cloud(na, seed), cloud(nb, seed + 100));
            let (an, bn) = nearest_both(&a, &b);
            let near = |p: &Point, to: &[Point]| {
                to.iter().map(|q| dist2(p, q)).fold(f32::INFINITY, f32::min)
            };
            assert!(
                an.iter()
                    .zip(&a)
                    .all(|(&d, p)| d.to_bits() == near(p, &b).to_bits())
            );
            assert!(
                bn.iter()
                    .zip(&b)
                    .all(|(&d, q)| d.to_bits() == near(q, &a).to_bits())
            );
            let small = chamfer_small(&a, &b);
            assert_eq!(small.to_bits(), chamfer(&a, &b).to_bits(), "{na}/{nb}");
            if na > 0 && nb > 0 {
                assert_eq!(
                    small.to_bits(),
                    chamfer_dense(&a, &b).to_bits(),
                    "{na}/{nb}"
                );
            }
        }
        // By hand: X = {(0,0,0)}, Y = {(1,0,0), (0,2,0)}.
        let (xn, yn) = nearest_both(&[[0.0; 3]], &[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]);
        assert_eq!((xn, yn), (vec![1.0], vec![1.0, 4.0]));
    }

    #[test]
    fn shared_with_known_nearest_equals_the_union() {
        let (shared, a, b) = (cloud(200, 8), cloud(37, 9), cloud(52, 10));
        let (an, bn) = nearest_both(&a, &b);
        let index = NearestIndex::new(&shared);
        let near = |p: &Point, own: f32| index.nearest_dist2(p, own);
        let got = chamfers_with_shared_near(shared.len(), near, &a, &an, &b, &bn).0;
        assert_eq!(got.to_bits(), chamfer_with_shared(&index, &a, &b).to_bits());
        let union = |x: &[Point]| shared.iter().chain(x).copied().collect::<Vec<_>>();
        assert!((got - chamfer_dense(&union(&a), &union(&b))).abs() < 1e-9);
    }
}
