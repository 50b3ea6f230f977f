//! Surface sampling: area-weighted random points on a mesh, then farthest point sampling (FPS).

use rand::{Rng, RngExt};

use crate::geometry::Point;
use crate::mesh::TriMesh;

/// Samples `n` points uniformly over the surface of `mesh` (triangles chosen with probability
/// proportional to their area, then uniform barycentric coordinates).
///
/// The mesh must be valid ([`TriMesh::validate`]); zero-area triangles are never chosen.
pub fn sample_surface(mesh: &TriMesh, n: usize, rng: &mut impl Rng) -> Vec<Point> {
    let areas = mesh.face_areas();
    let mut cumulative = Vec::with_capacity(areas.len());
    let mut total = 0.0f64;
    for a in &areas {
        total += a;
        cumulative.push(total);
    }
    (0..n)
        .map(|_| {
            let r = rng.random::<f64>() * total;
            // First triangle whose cumulative area exceeds r (skips zero-area faces).
            let f = cumulative.partition_point(|&c| c <= r).min(areas.len() - 1);
            let [a, b, c] =
                mesh.faces[f].map(|i| crate::geometry::to_vec(&mesh.vertices[i as usize]));
            let (u, v) = (rng.random::<f64>(), rng.random::<f64>());
            // sqrt trick: uniform over the triangle.
            let su = u.sqrt();
            let p = a * (1.0 - su) + b * (su * (1.0 - v)) + c * (su * v);
            crate::geometry::to_point(p)
        })
        .collect()
}

/// Farthest point sampling: picks `m` indices of `points`, starting from index 0, each next one
/// the point farthest (squared Euclidean) from those already picked; ties go to the lowest index.
///
/// When `m` exceeds the number of points, the indices repeat cyclically so the result always has
/// `m` entries (a part with fewer samples than asked is still usable).
pub fn farthest_point_sampling(points: &[Point], m: usize) -> Vec<usize> {
    let n = points.len();
    if n == 0 || m == 0 {
        return Vec::new();
    }
    if m >= n {
        return (0..m).map(|i| i % n).collect();
    }
    // Structure of arrays so the distance update vectorises.
    let xs: Vec<f32> = points.iter().map(|p| p[0]).collect();
    let ys: Vec<f32> = points.iter().map(|p| p[1]).collect();
    let zs: Vec<f32> = points.iter().map(|p| p[2]).collect();
    let mut min_d = vec![f32::INFINITY; n];
    let mut picked = Vec::with_capacity(m);
    let mut current = 0usize;
    for _ in 0..m {
        picked.push(current);
        current = update_and_argmax(
            &xs,
            &ys,
            &zs,
            &mut min_d,
            [xs[current], ys[current], zs[current]],
        );
    }
    picked
}

/// Lowers `min_d` by the distances to `(cx, cy, cz)` and returns the index of the largest
/// remaining value (first index on ties). Branch-free lane-wise passes so it vectorises; on
/// x86-64 with AVX2 (checked at run time) the same code is compiled for AVX2.
fn update_and_argmax(xs: &[f32], ys: &[f32], zs: &[f32], min_d: &mut [f32], c: [f32; 3]) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { update_and_argmax_avx2(xs, ys, zs, min_d, c) };
        }
    }
    update_and_argmax_portable(xs, ys, zs, min_d, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn update_and_argmax_avx2(
    xs: &[f32],
    ys: &[f32],
    zs: &[f32],
    min_d: &mut [f32],
    c: [f32; 3],
) -> usize {
    update_and_argmax_portable(xs, ys, zs, min_d, c)
}

#[inline(always)]
fn update_and_argmax_portable(
    xs: &[f32],
    ys: &[f32],
    zs: &[f32],
    min_d: &mut [f32],
    c: [f32; 3],
) -> usize {
    const L: usize = 16;
    let [cx, cy, cz] = c;
    let mut lane_max = [f32::NEG_INFINITY; L];
    let (mc, mr) = min_d.as_chunks_mut::<L>();
    let (xc, xr) = xs.as_chunks::<L>();
    let (yc, yr) = ys.as_chunks::<L>();
    let (zc, zr) = zs.as_chunks::<L>();
    for (((m, x), y), z) in mc.iter_mut().zip(xc).zip(yc).zip(zc) {
        for l in 0..L {
            let (dx, dy, dz) = (x[l] - cx, y[l] - cy, z[l] - cz);
            let d = (dx * dx + dy * dy + dz * dz).min(m[l]);
            m[l] = d;
            lane_max[l] = lane_max[l].max(d);
        }
    }
    let mut best = lane_max.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    for (((m, x), y), z) in mr.iter_mut().zip(xr).zip(yr).zip(zr) {
        let (dx, dy, dz) = (x - cx, y - cy, z - cz);
        *m = (dx * dx + dy * dy + dz * dz).min(*m);
        best = best.max(*m);
    }
    // First chunk holding the maximum (branch-free test per chunk), then the index inside it.
    let chunk = mc
        .iter()
        .position(|m| m.iter().fold(false, |any, &d| any | (d == best)));
    match chunk {
        Some(k) => k * L + mc[k].iter().position(|&d| d == best).unwrap_or(0),
        None => mc.len() * L + mr.iter().position(|&d| d == best).unwrap_or(0),
    }
}

/// Samples a part: `dense` surface points, then FPS down to `m`. Returns `(fps_points, dense)`.
pub fn sample_part(
    mesh: &TriMesh,
    m: usize,
    dense: usize,
    rng: &mut impl Rng,
) -> (Vec<Point>, Vec<Point>) {
    let dense_pts = sample_surface(mesh, dense.max(m), rng);
    let idx = farthest_point_sampling(&dense_pts, m);
    (idx.iter().map(|&i| dense_pts[i]).collect(), dense_pts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::dist2;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Naive O(n²·m) FPS: recomputes every point's distance to the picked set from scratch.
    fn naive_fps(points: &[Point], m: usize) -> Vec<usize> {
        let mut picked = vec![0usize];
        while picked.len() < m {
            let mut best = (f32::NEG_INFINITY, 0usize);
            for (i, p) in points.iter().enumerate() {
                let d = picked
                    .iter()
                    .map(|&j| dist2(p, &points[j]))
                    .fold(f32::INFINITY, f32::min);
                if d > best.0 {
                    best = (d, i);
                }
            }
            picked.push(best.1);
        }
        picked
    }

    fn random_points(n: usize, seed: u64) -> Vec<Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect()
    }

    #[test]
    fn fps_matches_naive_implementation() {
        for (n, m, seed) in [(37, 10, 1), (500, 64, 2), (1003, 100, 3)] {
            let pts = random_points(n, seed);
            assert_eq!(
                farthest_point_sampling(&pts, m),
                naive_fps(&pts, m),
                "n={n} m={m}"
            );
        }
    }

    #[test]
    fn fps_handles_ties_duplicates_and_small_inputs() {
        // Duplicated points: ties must go to the lowest index in both implementations.
        let mut pts = random_points(20, 4);
        pts.extend(pts.clone());
        assert_eq!(farthest_point_sampling(&pts, 15), naive_fps(&pts, 15));
        assert_eq!(farthest_point_sampling(&pts[..3], 5), vec![0, 1, 2, 0, 1]);
        assert!(farthest_point_sampling(&[], 5).is_empty());
    }

    #[test]
    fn surface_samples_lie_on_the_mesh_and_follow_area() {
        // Two triangles in the z=0 plane, one 3x the area of the other.
        let mesh = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
                [5.0, 0.0, 0.0],
                [2.0, 2.0, 0.0],
            ],
            faces: vec![[0, 1, 2], [3, 4, 5]],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pts = sample_surface(&mesh, 20_000, &mut rng);
        assert!(pts.iter().all(|p| p[2] == 0.0));
        let in_first = pts
            .iter()
            .filter(|p| p[0] <= 1.0 && p[0] + p[1] <= 1.0 + 1e-6)
            .count() as f64;
        let share = in_first / pts.len() as f64; // expected 0.5 / (0.5 + 3.0)
        assert!((share - 0.5 / 3.5).abs() < 0.01, "share {share}");
    }
}
