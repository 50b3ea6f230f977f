//! Nearest-neighbour search over 3D points with a k-d tree (`kiddo`), shared by contacts,
//! symmetry search, Chamfer on the CPU and the evaluation metrics; [`PartsIndex`] keeps one
//! tree per part, so the nearest point of any union of parts needs no tree of its own.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::geometry::{Point, dist2};

/// A k-d tree over a fixed point set.
pub struct NearestIndex {
    tree: Option<ImmutableKdTree<f32, 3>>,
    points: Vec<Point>,
}

impl NearestIndex {
    /// Builds the index. Points must be finite; an empty set gives an index that finds nothing.
    pub fn new(points: &[Point]) -> NearestIndex {
        let tree = if points.is_empty() {
            None
        } else {
            ImmutableKdTree::new_from_slice(points).ok()
        };
        NearestIndex {
            tree,
            points: points.to_vec(),
        }
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the index is empty.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The indexed points.
    pub fn points(&self) -> &[Point] {
        &self.points
    }

    /// `min(bound, d)`, d the squared distance from `q` to the nearest indexed point
    /// (`bound` when the index is empty; `f32::INFINITY` as the bound gives d alone).
    pub fn nearest_dist2(&self, q: &Point, bound: f32) -> f32 {
        self.nearest(q).map_or(bound, |(_, d)| d.min(bound))
    }

    /// Index and squared distance of the nearest indexed point to `q`, or `None` when empty.
    pub fn nearest(&self, q: &Point) -> Option<(usize, f32)> {
        match &self.tree {
            Some(tree) => {
                let r = tree
                    .query(q)
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute();
                Some((r.item as usize, r.distance))
            }
            // Only reached if the tree could not be built: exact linear scan.
            None => self
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| (i, dist2(p, q)))
                .min_by(|a, b| a.1.total_cmp(&b.1)),
        }
    }
}

/// One k-d tree per cloud (each posed part of a shape), with the cloud's bounding box.
///
/// The metrics ask, for every evaluated sample, for the nearest point among the shape's given
/// parts — a different union of its parts in each sample. A tree over each union was built
/// and dropped per sample (20 % of a 256-point evaluation, `fit-train --bench-eval`); these
/// trees are built once per shape, and a query visits only the parts whose box is nearer than
/// the best distance so far.
pub struct PartsIndex {
    parts: Vec<(NearestIndex, Point, Point)>,
}

impl PartsIndex {
    /// Indexes each cloud (empty clouds find nothing).
    pub fn new(clouds: impl IntoIterator<Item = Vec<Point>>) -> PartsIndex {
        let parts = clouds
            .into_iter()
            .map(|c| {
                let (lo, hi) = if c.is_empty() {
                    ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3])
                } else {
                    crate::geometry::bbox(&c)
                };
                (NearestIndex::new(&c), lo, hi)
            })
            .collect();
        PartsIndex { parts }
    }

    /// Number of clouds.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Whether there are no clouds.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// The points of cloud `i`.
    pub fn cloud(&self, i: usize) -> &[Point] {
        self.parts[i].0.points()
    }

    /// `min(bound, d)`, d the squared distance from `q` to the nearest point of the clouds
    /// `among` (`f32::INFINITY` when they hold none). Exactly the minimum a single tree over
    /// their union finds: a box's distance is computed in [`dist2`]'s order from coordinates
    /// that bound each point's, so it never exceeds a point's distance, and a cloud is skipped
    /// only when its box lies at the best distance found so far (at most `bound`) or beyond.
    pub fn nearest_among(&self, q: &Point, among: &[usize], bound: f32) -> f32 {
        // The clouds' box distances, visited nearest first so that the first tree searched
        // usually holds the answer and the rest are skipped (on the stack up to 64 clouds).
        const STACK: usize = 64;
        let mut stack = [(0.0f32, 0usize); STACK];
        let mut heap = Vec::new();
        let boxes: &mut [(f32, usize)] = if among.len() <= STACK {
            &mut stack[..among.len()]
        } else {
            heap.resize(among.len(), (0.0, 0));
            &mut heap
        };
        for (slot, &i) in boxes.iter_mut().zip(among) {
            *slot = (self.box_dist2(q, i), i);
        }
        boxes.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut best = bound;
        for &(lower, i) in boxes.iter() {
            if lower >= best {
                break;
            }
            best = self.parts[i].0.nearest_dist2(q, best);
        }
        best
    }

    /// Squared distance from `q` to cloud `i`'s bounding box, in [`dist2`]'s order (infinite
    /// for an empty cloud).
    fn box_dist2(&self, q: &Point, i: usize) -> f32 {
        let (index, lo, hi) = &self.parts[i];
        if index.is_empty() {
            return f32::INFINITY;
        }
        let gap = |c: usize| {
            if q[c] < lo[c] {
                lo[c] - q[c]
            } else if q[c] > hi[c] {
                q[c] - hi[c]
            } else {
                0.0
            }
        };
        let (dx, dy, dz) = (gap(0), gap(1), gap(2));
        dx * dx + dy * dy + dz * dz
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn nearest_matches_linear_scan() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let pts: Vec<Point> = (0..2000)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect();
        let idx = NearestIndex::new(&pts);
        for _ in 0..200 {
            let q: Point = [rng.random(), rng.random(), rng.random()];
            let (_, d) = idx.nearest(&q).unwrap();
            let best = pts
                .iter()
                .map(|p| dist2(p, &q))
                .fold(f32::INFINITY, f32::min);
            assert!((d - best).abs() <= 1e-7, "{d} vs {best}");
        }
        assert!(NearestIndex::new(&[]).nearest(&[0.0; 3]).is_none());
    }

    #[test]
    fn parts_index_equals_one_tree_over_the_union_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        // Five clouds in separate boxes (one empty), so some boxes are skipped.
        let clouds: Vec<Vec<Point>> = (0..5)
            .map(|c| {
                let n = if c == 3 { 0 } else { 150 + 30 * c };
                (0..n)
                    .map(|_| {
                        [
                            c as f32 + rng.random::<f32>() * 0.5,
                            rng.random::<f32>(),
                            rng.random::<f32>() * 0.2,
                        ]
                    })
                    .collect()
            })
            .collect();
        let index = PartsIndex::new(clouds.clone());
        assert_eq!(index.len(), 5);
        assert_eq!(index.cloud(2), &clouds[2][..]);
        for among in [vec![0, 1, 2, 3, 4], vec![4, 0], vec![2], vec![3], vec![]] {
            let union: Vec<Point> = among.iter().flat_map(|&i| clouds[i].clone()).collect();
            let one = NearestIndex::new(&union);
            for _ in 0..300 {
                let q: Point = [
                    rng.random::<f32>() * 6.0 - 0.5,
                    rng.random::<f32>() * 1.4 - 0.2,
                    rng.random::<f32>() * 0.6 - 0.2,
                ];
                let want = one.nearest(&q).map_or(f32::INFINITY, |(_, d)| d);
                let got = index.nearest_among(&q, &among, f32::INFINITY);
                assert_eq!(got.to_bits(), want.to_bits(), "{among:?} {q:?}");
                // With a bound, the minimum of the bound and the union's nearest.
                let bound = rng.random::<f32>() * 0.3;
                let got = index.nearest_among(&q, &among, bound);
                assert_eq!(got.to_bits(), want.min(bound).to_bits(), "{among:?} {q:?}");
            }
        }
    }
}
