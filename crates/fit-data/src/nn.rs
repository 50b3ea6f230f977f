//! Nearest-neighbour search over 3D points with a k-d tree (`kiddo`), shared by contacts,
//! symmetry search, Chamfer on the CPU and the evaluation metrics.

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
}
