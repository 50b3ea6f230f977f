//! Shape normalisation and PCA canonicalisation of parts.
//!
//! **Shape normalisation** (PartNet's convention): the shape is translated so the centre of the
//! axis-aligned bounding box of all its mesh vertices is at the origin, and scaled so that box's
//! diagonal has length 1. `p_normalised = (p − centre) / scale`.
//!
//! **Part canonicalisation**: the centroid of the part's sampled points goes to the origin and
//! the principal axes (eigenvectors of the covariance, largest variance first) become x, y, z.
//! Axis signs are chosen deterministically: positive third moment along the axis when the part
//! is clearly asymmetric along it, otherwise the axis' largest component (in the shape frame)
//! positive; z = x × y so the frame is right-handed. The ground-truth pose `(R, t)` then
//! satisfies `R · p_canonical + t = p_shape`.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::geometry::{Point, Pose, to_point, to_vec};
use crate::mesh::TriMesh;

/// Where a shape was moved and how much it was scaled: `p_normalised = (p − centre) / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// Bounding-box centre in the original frame.
    pub centre: Point,
    /// Bounding-box diagonal in the original units.
    pub scale: f32,
}

impl Normalisation {
    /// The normalisation of a set of meshes (one shape): bbox centre, unit bbox diagonal.
    pub fn of_meshes<'a>(meshes: impl IntoIterator<Item = &'a TriMesh>) -> Normalisation {
        let all: Vec<Point> = meshes
            .into_iter()
            .flat_map(|m| m.vertices.iter().copied())
            .collect();
        Self::of_points(&all)
    }

    /// The normalisation of a point set: bbox centre, unit bbox diagonal.
    pub fn of_points(points: &[Point]) -> Normalisation {
        let (lo, hi) = crate::geometry::bbox(points);
        let centre = [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ];
        let diag =
            ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt();
        Normalisation {
            centre,
            scale: if diag > 0.0 { diag } else { 1.0 },
        }
    }

    /// Maps a point into the normalised frame.
    pub fn apply(&self, p: &Point) -> Point {
        [
            (p[0] - self.centre[0]) / self.scale,
            (p[1] - self.centre[1]) / self.scale,
            (p[2] - self.centre[2]) / self.scale,
        ]
    }

    /// Maps a point from the normalised frame back to the original one.
    pub fn invert(&self, p: &Point) -> Point {
        [
            p[0] * self.scale + self.centre[0],
            p[1] * self.scale + self.centre[1],
            p[2] * self.scale + self.centre[2],
        ]
    }
}

/// A part in its canonical frame, with the pose that puts it back.
#[derive(Debug, Clone, PartialEq)]
pub struct Canonical {
    /// The points in the canonical frame.
    pub points: Vec<Point>,
    /// `R · p_canonical + t = p_shape`.
    pub pose: Pose,
}

/// Relative third-moment magnitude under which an axis counts as symmetric (sampling noise of
/// the third moment of 1000 points is a few percent of σ³).
const SKEW_THRESHOLD: f64 = 0.25;

/// Canonicalises a part's points with PCA (see the module documentation for the conventions).
pub fn canonicalise(points: &[Point]) -> Canonical {
    let n = points.len().max(1) as f64;
    let centroid: Vector3<f64> = points.iter().map(to_vec).sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = to_vec(p) - centroid;
        cov += d * d.transpose();
    }
    cov /= n;
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    // Largest variance first; stable order for equal eigenvalues.
    order.sort_by(|&a, &b| {
        eig.eigenvalues[b]
            .total_cmp(&eig.eigenvalues[a])
            .then(a.cmp(&b))
    });
    let mut axes = [Vector3::zeros(); 3];
    for (k, &i) in order.iter().enumerate() {
        axes[k] = eig.eigenvectors.column(i).into_owned().normalize();
    }
    let lambdas = order.map(|i| eig.eigenvalues[i].max(0.0));
    for pair in [(0usize, 1usize), (1, 2)] {
        if lambdas[pair.1] > DEGENERATE_RATIO * lambdas[pair.0] {
            align_degenerate_pair(points, &centroid, &mut axes, pair);
        }
    }
    for axis in axes.iter_mut().take(2) {
        if sign_of_axis(points, &centroid, axis) < 0.0 {
            *axis = -*axis;
        }
    }
    axes[2] = axes[0].cross(&axes[1]).normalize();
    let r = Matrix3::from_columns(&axes);
    let pose = Pose::from_rotation(&r, centroid);
    // Use the stored (f32) pose to express the points, so R·p + t reproduces them to f32 accuracy.
    let canonical = pose.apply_inverse(points);
    Canonical {
        points: canonical,
        pose,
    }
}

/// Two principal variances closer than this ratio leave their axes poorly defined (a square or
/// round cross-section, and sampling noise of a few percent on top): such a pair is turned
/// within its plane to fit the part's faces. Below it, PCA's axes are clear.
const DEGENERATE_RATIO: f64 = 0.5;

/// Turns axes `pair` within their plane to the angle whose projected bounding rectangle has the
/// least area (coarse-to-fine search over a quarter turn), so a square leg's frame follows its
/// faces and its canonical bounding box is well defined.
fn align_degenerate_pair(
    points: &[Point],
    centroid: &Vector3<f64>,
    axes: &mut [Vector3<f64>; 3],
    pair: (usize, usize),
) {
    let (a, b) = (axes[pair.0], axes[pair.1]);
    let proj: Vec<(f64, f64)> = points
        .iter()
        .map(|p| {
            let d = to_vec(p) - centroid;
            (d.dot(&a), d.dot(&b))
        })
        .collect();
    let area = |t: f64| {
        let (c, s) = (t.cos(), t.sin());
        let (mut lo_u, mut hi_u, mut lo_v, mut hi_v) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(u, v) in &proj {
            let (ru, rv) = (c * u + s * v, -s * u + c * v);
            lo_u = lo_u.min(ru);
            hi_u = hi_u.max(ru);
            lo_v = lo_v.min(rv);
            hi_v = hi_v.max(rv);
        }
        (hi_u - lo_u) * (hi_v - lo_v)
    };
    let quarter = std::f64::consts::FRAC_PI_2;
    let mut best = (area(0.0), 0.0);
    for k in 1..90 {
        let t = quarter * k as f64 / 90.0;
        let v = area(t);
        if v < best.0 - 1e-12 {
            best = (v, t);
        }
    }
    let mut step = quarter / 90.0;
    for _ in 0..12 {
        step *= 0.5;
        for t in [best.1 - step, best.1 + step] {
            let v = area(t);
            if v < best.0 - 1e-12 {
                best = (v, t);
            }
        }
    }
    let (c, s) = (best.1.cos(), best.1.sin());
    let (mut u, mut v) = (a * c + b * s, b * c - a * s);
    // Keep the larger spread first.
    let spread = |w: &Vector3<f64>| {
        points
            .iter()
            .map(|p| (to_vec(p) - centroid).dot(w).powi(2))
            .sum::<f64>()
    };
    if spread(&v) > spread(&u) {
        std::mem::swap(&mut u, &mut v);
    }
    axes[pair.0] = u;
    axes[pair.1] = v;
}

fn sign_of_axis(points: &[Point], centroid: &Vector3<f64>, axis: &Vector3<f64>) -> f64 {
    let n = points.len().max(1) as f64;
    let (mut m2, mut m3) = (0.0, 0.0);
    for p in points {
        let s = (to_vec(p) - centroid).dot(axis);
        m2 += s * s;
        m3 += s * s * s;
    }
    let sigma = (m2 / n).sqrt();
    let skew = m3 / n;
    if sigma > 0.0 && skew.abs() > SKEW_THRESHOLD * sigma.powi(3) {
        return skew.signum();
    }
    // Symmetric along this axis: fall back to the orientation of the axis itself.
    let mut best = 0;
    for a in 1..3 {
        if axis[a].abs() > axis[best].abs() + 1e-9 {
            best = a;
        }
    }
    if axis[best] >= 0.0 { 1.0 } else { -1.0 }
}

/// Extents of the axis-aligned bounding box of canonical points (sorted by PCA axis), used to
/// compare parts geometrically.
pub fn extents(canonical_points: &[Point]) -> [f32; 3] {
    let (lo, hi) = crate::geometry::bbox(canonical_points);
    [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]
}

/// Centroid of a point set.
pub fn centroid(points: &[Point]) -> Point {
    let n = points.len().max(1) as f64;
    to_point(points.iter().map(to_vec).sum::<Vector3<f64>>() / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::dist2;
    use nalgebra::Rotation3;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn blob(seed: u64) -> Vec<Point> {
        // An anisotropic cloud, skewed along its two main axes.
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..1000)
            .map(|_| {
                let u: f32 = rng.random();
                let v: f32 = rng.random();
                [u * u * 0.8, v * v * v * 0.3, rng.random::<f32>() * 0.1]
            })
            .collect()
    }

    #[test]
    fn pose_round_trip_below_1e5() {
        let rot = Rotation3::from_euler_angles(0.4, 1.0, -2.2);
        let pts: Vec<Point> = blob(1)
            .iter()
            .map(|p| to_point(rot * to_vec(p) + Vector3::new(0.3, -0.1, 0.2)))
            .collect();
        let c = canonicalise(&pts);
        let back = c.pose.apply(&c.points);
        let worst = pts
            .iter()
            .zip(&back)
            .map(|(a, b)| dist2(a, b).sqrt())
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "round trip error {worst}");
        let qn: f32 = c.pose.q.iter().map(|x| x * x).sum();
        assert!((qn - 1.0).abs() < 1e-6);
        let r = c.pose.rotation();
        assert!((r.determinant() - 1.0).abs() < 1e-6, "right-handed");
    }

    #[test]
    fn canonical_frame_is_centred_and_sorted_by_variance() {
        let c = canonicalise(&blob(2));
        let m = centroid(&c.points);
        assert!(m.iter().all(|x| x.abs() < 1e-5));
        let var = |a: usize| c.points.iter().map(|p| p[a] * p[a]).sum::<f32>();
        assert!(var(0) >= var(1) && var(1) >= var(2));
    }

    #[test]
    fn asymmetric_part_canonicalises_to_the_same_cloud_in_any_pose() {
        let base = blob(3);
        let a = canonicalise(&base);
        for (i, euler) in [(0.1, 0.2, 0.3), (2.0, -1.0, 0.5), (-0.7, 2.9, 1.4)]
            .iter()
            .enumerate()
        {
            let rot = Rotation3::from_euler_angles(euler.0, euler.1, euler.2);
            let moved: Vec<Point> = base
                .iter()
                .map(|p| to_point(rot * to_vec(p) + Vector3::new(i as f64, 0.0, 1.0)))
                .collect();
            let b = canonicalise(&moved);
            let worst = a
                .points
                .iter()
                .zip(&b.points)
                .map(|(p, q)| dist2(p, q).sqrt())
                .fold(0.0, f32::max);
            assert!(worst < 1e-4, "pose {i}: canonical clouds differ by {worst}");
        }
    }

    #[test]
    fn square_cross_section_gets_face_aligned_extents() {
        // Surface samples of a 0.05 x 1.0 x 0.05 square bar, turned 30° about its long axis
        // and tilted: its canonical extents must be the bar's, not the √2-larger diagonal box.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let bar = crate::synth::primitives::cuboid([0.025, 0.5, 0.025]);
        let rot = Rotation3::from_euler_angles(0.2, std::f64::consts::FRAC_PI_6, 0.1);
        let moved = bar.map_vertices(|p| to_point(rot * to_vec(p)));
        let pts = crate::sampling::sample_surface(&moved, 2000, &mut rng);
        let e = extents(&canonicalise(&pts).points);
        assert!((e[0] - 1.0).abs() < 0.02, "{e:?}");
        assert!(
            (e[1] - 0.05).abs() < 0.002 && (e[2] - 0.05).abs() < 0.002,
            "{e:?}"
        );
    }

    #[test]
    fn normalisation_centres_and_scales_to_unit_diagonal() {
        let pts = vec![[1.0, 2.0, 3.0], [4.0, 6.0, 3.0]];
        let n = Normalisation::of_points(&pts);
        assert_eq!(n.centre, [2.5, 4.0, 3.0]);
        assert!((n.scale - 5.0).abs() < 1e-6);
        let a = n.apply(&pts[0]);
        assert!((dist2(&a, &n.apply(&pts[1])).sqrt() - 1.0).abs() < 1e-6);
        assert!(dist2(&n.invert(&a), &pts[0]) < 1e-10);
    }
}
