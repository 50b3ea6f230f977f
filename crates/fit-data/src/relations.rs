//! Relations between the parts of a shape: geometric-equivalence classes, contacts and the
//! shape's mirror-symmetry plane.

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Unit, Vector3};

use crate::chamfer::one_sided;
use crate::geometry::{Plane, Point, Pose, dist2, to_vec};
use crate::nn::NearestIndex;

/// Default relative tolerance on canonical bounding-box extents for two parts to count as
/// geometrically identical (10%, as in DGL's `geo_part_ids`).
pub const DEFAULT_EQUIVALENCE_TOLERANCE: f32 = 0.10;

/// Whether two parts' canonical extents agree within `tol` relative difference on every axis.
pub fn same_geometry(a: &[f32; 3], b: &[f32; 3], tol: f32) -> bool {
    // Absolute floor for (near-)flat axes so two flat panels compare by their other extents.
    let floor = 1e-4 * a.iter().chain(b).fold(0.0f32, |m, x| m.max(*x));
    (0..3).all(|i| (a[i] - b[i]).abs() <= tol * a[i].max(b[i]) + floor)
}

/// Geometric-equivalence classes: parts with equal `keys` (semantic labels, or `()` for
/// unlabelled parts) and extents within `tol` share a class. Greedy: each part joins the first
/// class whose first member it matches. Classes are numbered 0.. in order of first appearance.
pub fn equivalence_classes<K: PartialEq>(keys: &[K], extents: &[[f32; 3]], tol: f32) -> Vec<usize> {
    let mut reps: Vec<usize> = Vec::new();
    let mut class = Vec::with_capacity(keys.len());
    for i in 0..keys.len() {
        match reps
            .iter()
            .position(|&r| keys[r] == keys[i] && same_geometry(&extents[r], &extents[i], tol))
        {
            Some(c) => class.push(c),
            None => {
                reps.push(i);
                class.push(reps.len() - 1);
            }
        }
    }
    class
}

/// Default bound on [`canonical_chamfer`] for two parts to count as geometrically identical
/// (see [`geometric_classes`]). Measured at 256 points a part on 51 real IKEA models (the
/// development set of `docs/data.md`), over the 295 part pairs of one item whose extents agree
/// within 10 %: copies of one mesh reach 0.014 (median 0.007: sampling noise); other meshes of
/// the same board, up to holes or tessellation, stay under 0.011; the first different shapes
/// are at 0.035 (a table's two rails of one box, one 37 % less surface) and a drawer's front
/// against its sides at 0.096–0.114.
/// Clouds of fewer points than [`EQUIVALENCE_REFERENCE_POINTS`] have more sampling noise
/// (about 1/N): the bound grows in proportion for them.
pub const DEFAULT_EQUIVALENCE_CHAMFER: f32 = 0.02;

/// The point count [`DEFAULT_EQUIVALENCE_CHAMFER`] was measured at.
pub const EQUIVALENCE_REFERENCE_POINTS: usize = 256;

/// Axes thinner than this share of a part's longest extent are scaled as if they were this
/// thick, so a flat panel's noise across its thickness is not magnified without bound.
const THIN_AXIS: f32 = 0.05;

/// The four proper sign flips of the canonical axes (the identity and the three half turns).
pub const PROPER_FLIPS: [[f32; 3]; 4] = [
    [1.0, 1.0, 1.0],
    [1.0, -1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
];

/// The four improper sign flips of the canonical axes (the three mirrors and the inversion).
pub const IMPROPER_FLIPS: [[f32; 3]; 4] = [
    [-1.0, 1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, -1.0],
    [-1.0, -1.0, -1.0],
];

/// How different two parts' shapes are, whatever their poses and scale: the Chamfer distance
/// between their canonical clouds after each axis is divided by the larger of the two parts'
/// extents along it (a common box of unit size, so a leg's round or square section counts as
/// much as its length, axes thinner than [`THIN_AXIS`] of the longest held at that share), the
/// least over the four proper sign flips of the canonical axes (PCA leaves a nearly symmetric
/// axis' sign to a convention that two copies of a part turned differently may resolve
/// differently). Two samplings of one surface differ by sampling noise only.
pub fn canonical_chamfer(a: &[Point], b: &[Point]) -> f64 {
    canonical_chamfer_flipped(a, b, &PROPER_FLIPS)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

/// [`canonical_chamfer`]'s distance for each of `flips` (applied to `b`'s canonical axes), in
/// order: with [`IMPROPER_FLIPS`], how far `b`'s mirror image is from `a`.
pub fn canonical_chamfer_flipped(a: &[Point], b: &[Point], flips: &[[f32; 3]]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        let d = if a.len() == b.len() {
            0.0
        } else {
            f64::INFINITY
        };
        return vec![d; flips.len()];
    }
    let (ea, eb) = (crate::canonical::extents(a), crate::canonical::extents(b));
    let e = [ea[0].max(eb[0]), ea[1].max(eb[1]), ea[2].max(eb[2])];
    let longest = e[0].max(e[1]).max(e[2]);
    if longest <= 0.0 {
        return vec![0.0; flips.len()];
    }
    let unit = e.map(|x| 1.0 / x.max(THIN_AXIS * longest));
    let scaled = |c: &[Point], f: &[f32; 3]| -> Vec<Point> {
        c.iter()
            .map(|p| {
                [
                    p[0] * f[0] * unit[0],
                    p[1] * f[1] * unit[1],
                    p[2] * f[2] * unit[2],
                ]
            })
            .collect()
    };
    let a = scaled(a, &PROPER_FLIPS[0]);
    flips
        .iter()
        .map(|f| crate::chamfer::chamfer_small(&a, &scaled(b, f)))
        .collect()
}

/// The Chamfer bound of [`geometric_classes`] for clouds of `a` and `b` points: `chamfer_tol`,
/// scaled by `256 / n` for clouds of `n < 256` points, whose sampling noise is larger.
pub fn equivalence_bound(a: usize, b: usize, chamfer_tol: f32) -> f64 {
    let n = a.min(b).max(1);
    let noise = (EQUIVALENCE_REFERENCE_POINTS as f64 / n as f64).max(1.0);
    chamfer_tol as f64 * noise
}

/// Geometric-equivalence classes decided by geometry alone, the same on every data source
/// (labels play no part: real furniture is mostly unlabelled, and a seat and a back of one size
/// are different parts): two parts are identical when their canonical extents agree within
/// `tol` on every axis ([`same_geometry`]) and their [`canonical_chamfer`] is at most
/// `chamfer_tol` (times `EQUIVALENCE_REFERENCE_POINTS / N` for clouds of N < 256 points,
/// whose sampling noise is larger). Greedy: each part joins the first class whose first member
/// it matches. Classes are numbered 0.. in order of first appearance.
pub fn geometric_classes(clouds: &[&[Point]], tol: f32, chamfer_tol: f32) -> Vec<usize> {
    let extents: Vec<[f32; 3]> = clouds
        .iter()
        .map(|c| crate::canonical::extents(c))
        .collect();
    let mut reps: Vec<usize> = Vec::new();
    let mut class = Vec::with_capacity(clouds.len());
    for i in 0..clouds.len() {
        let same = |&r: &usize| {
            same_geometry(&extents[r], &extents[i], tol)
                && canonical_chamfer(clouds[r], clouds[i])
                    <= equivalence_bound(clouds[r].len(), clouds[i].len(), chamfer_tol)
        };
        match reps.iter().position(same) {
            Some(c) => class.push(c),
            None => {
                reps.push(i);
                class.push(reps.len() - 1);
            }
        }
    }
    class
}

/// Part-aware position indices of a set from its class ids: `(inter, intra)`, where `inter` is
/// the class' index among the classes of this set (first appearance order) and `intra` the
/// part's index among the earlier members of its class.
pub fn position_indices(classes: &[usize]) -> (Vec<usize>, Vec<usize>) {
    let mut seen: Vec<(usize, usize)> = Vec::new(); // (class id, count so far)
    let mut inter = Vec::with_capacity(classes.len());
    let mut intra = Vec::with_capacity(classes.len());
    for &c in classes {
        match seen.iter_mut().position(|(id, _)| *id == c) {
            Some(k) => {
                inter.push(k);
                intra.push(seen[k].1);
                seen[k].1 += 1;
            }
            None => {
                inter.push(seen.len());
                intra.push(0);
                seen.push((c, 1));
            }
        }
    }
    (inter, intra)
}

/// Default contact threshold (Euclidean distance in the normalised shape frame).
pub const DEFAULT_CONTACT_THRESHOLD: f32 = 0.01;

/// Contact points, `P × P × 4` row-major: `[flag, x, y, z]` with the point in the canonical
/// frame of the row's part. Two parts are in contact when their closest sample points are
/// closer than `threshold`; the contact point is the midpoint of that closest pair, expressed in
/// each part's own frame, so that at ground-truth poses `T_i(c_ij) = T_j(c_ji)` exactly (DGL's
/// convention).
///
/// `query[i]` are part i's points in the shape frame (its FPS points), `dense[i]` a denser
/// sampling of the same surface, used as the search target.
pub fn contact_points(
    query: &[Vec<Point>],
    dense: &[Vec<Point>],
    poses: &[Pose],
    threshold: f32,
) -> Vec<f32> {
    let p = query.len();
    let mut out = vec![0.0f32; p * p * 4];
    let boxes: Vec<(Point, Point)> = dense.iter().map(|d| crate::geometry::bbox(d)).collect();
    let near = |a: usize, b: usize| {
        (0..3).all(|k| {
            boxes[a].0[k] - threshold <= boxes[b].1[k] && boxes[b].0[k] - threshold <= boxes[a].1[k]
        })
    };
    let indexes: Vec<NearestIndex> = dense.iter().map(|d| NearestIndex::new(d)).collect();
    for i in 0..p {
        for j in i + 1..p {
            if !near(i, j) {
                continue;
            }
            let mut best: Option<(f32, Point, Point)> = None;
            for (from, to) in [(i, j), (j, i)] {
                // Only points inside the other part's box grown by the threshold can be in contact.
                let (lo, hi) = boxes[to];
                let inside = |q: &&Point| {
                    (0..3).all(|k| q[k] >= lo[k] - threshold && q[k] <= hi[k] + threshold)
                };
                for q in query[from].iter().filter(inside) {
                    if let Some((k, d)) = indexes[to].nearest(q)
                        && best.is_none_or(|b| d < b.0)
                    {
                        let other = indexes[to].points()[k];
                        let (a, b) = if from == i { (*q, other) } else { (other, *q) };
                        best = Some((d, a, b));
                    }
                }
            }
            let Some((d2, a, b)) = best else { continue };
            if d2.sqrt() >= threshold {
                continue;
            }
            let mid = [
                (a[0] + b[0]) * 0.5,
                (a[1] + b[1]) * 0.5,
                (a[2] + b[2]) * 0.5,
            ];
            for (row, col) in [(i, j), (j, i)] {
                let c = poses[row].apply_inverse(&[mid])[0];
                let o = (row * p + col) * 4;
                out[o..o + 4].copy_from_slice(&[1.0, c[0], c[1], c[2]]);
            }
        }
    }
    out
}

/// A shape's mirror-symmetry plane and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Symmetry {
    /// The plane.
    pub plane: Plane,
    /// Chamfer distance between the shape's sample and its mirror image (0 = perfectly symmetric).
    pub residual: f64,
}

/// Points used for the symmetry search (a subsample keeps it to milliseconds per shape).
pub const SYMMETRY_SAMPLE: usize = 2048;

/// Searches the mirror plane that best maps `points` onto themselves: candidates are the
/// planes through the centroid normal to the coordinate axes and to the principal axes; the
/// best one is refined by a pattern search over the normal's direction and the offset.
/// The residual is the Chamfer distance between the points and their mirror image.
pub fn symmetry_plane(points: &[Point]) -> Symmetry {
    let index = NearestIndex::new(points);
    let score = |plane: &Plane| 2.0 * one_sided(&plane.mirror(points), &index);
    let centroid = to_vec(&crate::canonical::centroid(points));
    let mut cov = Matrix3::<f64>::zeros();
    for p in points {
        let d = to_vec(p) - centroid;
        cov += d * d.transpose();
    }
    let eig = SymmetricEigen::new(cov);
    let mut normals: Vec<Vector3<f64>> = vec![Vector3::x(), Vector3::y(), Vector3::z()];
    normals.extend((0..3).map(|i| eig.eigenvectors.column(i).into_owned()));
    let mut best = normals
        .iter()
        .map(|n| {
            let plane = Plane::through(*n, centroid);
            (score(&plane), plane)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("six candidates");
    let extent = points
        .iter()
        .map(|p| dist2(p, &crate::geometry::to_point(centroid)).sqrt())
        .fold(0.0f32, f32::max) as f64;
    let (mut angle, mut shift) = (4.0f64.to_radians(), 0.02 * extent.max(1e-6));
    for _level in 0..5 {
        for _iter in 0..8 {
            let step = local_moves(&best.1, angle, shift)
                .into_iter()
                .map(|pl| (score(&pl), pl))
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .expect("six moves");
            if step.0 < best.0 {
                best = step;
            } else {
                break;
            }
        }
        angle *= 0.5;
        shift *= 0.5;
    }
    // Canonical orientation of the plane: the normal's largest component positive.
    let mut plane = best.1;
    let big = (0..3)
        .max_by(|&a, &b| plane.n[a].abs().total_cmp(&plane.n[b].abs()))
        .unwrap_or(0);
    if plane.n[big] < 0.0 {
        plane = Plane {
            n: plane.n.map(|c| -c),
            d: -plane.d,
        };
    }
    Symmetry {
        plane,
        residual: best.0,
    }
}

/// The six neighbours of `plane` in the local search: its normal tilted by ±`angle` about two
/// axes perpendicular to it, and its offset moved by ±`shift`.
fn local_moves(plane: &Plane, angle: f64, shift: f64) -> Vec<Plane> {
    let n = Vector3::from(plane.n);
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = n.cross(&helper).normalize();
    let v = n.cross(&u);
    let mut moves: Vec<Plane> = Vec::with_capacity(6);
    for axis in [u, v] {
        for s in [angle, -angle] {
            let rot = Rotation3::from_axis_angle(&Unit::new_normalize(axis), s);
            let m = rot * n;
            moves.push(Plane {
                n: [m.x, m.y, m.z],
                d: plane.d,
            });
        }
    }
    for d in [plane.d + shift, plane.d - shift] {
        moves.push(Plane { d, ..*plane });
    }
    moves
}

/// Takes up to `budget` points spread over the parts: the first points of each part's FPS
/// ordering, which are themselves a farthest-point subsample of that part.
pub fn fps_prefix_sample(parts: &[Vec<Point>], budget: usize) -> Vec<Point> {
    if parts.is_empty() {
        return Vec::new();
    }
    let per = budget.div_ceil(parts.len()).max(1);
    parts
        .iter()
        .flat_map(|p| p.iter().take(per).copied())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equivalence_respects_labels_and_tolerance() {
        let ext = [
            [1.0, 0.1, 0.1],
            [1.05, 0.1, 0.1],
            [1.0, 0.1, 0.1],
            [0.5, 0.1, 0.1],
        ];
        let labels = ["leg", "leg", "bar", "leg"];
        assert_eq!(equivalence_classes(&labels, &ext, 0.1), vec![0, 0, 1, 2]);
        assert_eq!(equivalence_classes(&[(); 4], &ext, 0.1), vec![0, 0, 0, 1]);
        assert_eq!(
            equivalence_classes(&[(); 2], &[[1.0, 0.1, 0.1], [1.2, 0.1, 0.1]], 0.1),
            vec![0, 1]
        );
    }

    /// A part's canonical cloud: `n` FPS points of `mesh`'s surface, sampled with `seed`.
    fn canonical_cloud(mesh: &crate::mesh::TriMesh, n: usize, seed: u64) -> Vec<Point> {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (fps, _) = crate::sampling::sample_part(mesh, n, 10 * n, &mut rng);
        crate::canonical::canonicalise(&fps).points
    }

    #[test]
    fn canonical_chamfer_is_the_least_flipped_chamfer_in_the_common_unit_box() {
        // An asymmetric cloud (no flip maps it onto itself) against a half-turned copy: 0.
        let a: Vec<Point> = vec![[2.0, 0.0, 0.0], [-1.0, 0.5, 0.0], [0.0, -0.2, 0.3]];
        let half_turn: Vec<Point> = a.iter().map(|p| [-p[0], p[1], -p[2]]).collect();
        assert_eq!(canonical_chamfer(&a, &half_turn), 0.0);
        // Against a copy moved by 0.1 along y: extents 3 × 0.7 × 0.3 for both (the longest
        // 3, so no axis under the 5 % floor), each axis divided by its extent, each flip tried
        // by brute force.
        let moved: Vec<Point> = a.iter().map(|p| [p[0], p[1] + 0.1, p[2]]).collect();
        let unit = |c: &[Point], f: &[f32; 3]| -> Vec<Point> {
            c.iter()
                .map(|p| [p[0] * f[0] / 3.0, p[1] * f[1] / 0.7, p[2] * f[2] / 0.3])
                .collect()
        };
        let brute = PROPER_FLIPS
            .iter()
            .map(|f| crate::chamfer::chamfer_dense(&unit(&a, &PROPER_FLIPS[0]), &unit(&moved, f)))
            .fold(f64::INFINITY, f64::min);
        assert!((canonical_chamfer(&a, &moved) - brute).abs() < 1e-6);
        // By hand, the identity flip: each point moved by 0.1 / 0.7 = 1/7 in the unit box,
        // (1/7)² a point and a side, two sides; no other flip is closer.
        assert!((brute - 2.0 / 49.0).abs() < 1e-6, "{brute}");
    }

    #[test]
    fn geometry_alone_decides_equivalence() {
        use crate::synth::primitives::{cuboid, frustum};
        // A round leg sampled twice (as two meshes of one shape are), a tapered leg of the
        // same box, a board of the same box as a back and a seat 20 % longer.
        let leg = frustum(0.02, 0.02, 0.4, 24);
        let round = frustum(0.02, 0.005, 0.4, 24);
        let back = cuboid([0.2, 0.15, 0.01]);
        let seat = cuboid([0.24, 0.15, 0.01]);
        let clouds = [
            canonical_cloud(&leg, 256, 1),
            canonical_cloud(&leg, 256, 2),
            canonical_cloud(&round, 256, 3),
            canonical_cloud(&back, 256, 4),
            canonical_cloud(&seat, 256, 5),
            canonical_cloud(&back, 256, 6),
        ];
        let refs: Vec<&[Point]> = clouds.iter().map(Vec::as_slice).collect();
        let classes = geometric_classes(
            &refs,
            DEFAULT_EQUIVALENCE_TOLERANCE,
            DEFAULT_EQUIVALENCE_CHAMFER,
        );
        assert_eq!(classes, vec![0, 0, 1, 2, 3, 2]);
        // Sampling noise sits well under the bound, a straight leg against a tapered one above.
        let noise = canonical_chamfer(&clouds[0], &clouds[1]);
        let shape = canonical_chamfer(&clouds[0], &clouds[2]);
        assert!(noise < 0.5 * DEFAULT_EQUIVALENCE_CHAMFER as f64, "{noise}");
        assert!(shape > DEFAULT_EQUIVALENCE_CHAMFER as f64, "{shape}");
    }

    #[test]
    fn position_indices_by_hand() {
        let (inter, intra) = position_indices(&[5, 2, 5, 5, 9, 2]);
        assert_eq!(inter, vec![0, 1, 0, 0, 2, 1]);
        assert_eq!(intra, vec![0, 0, 1, 2, 0, 1]);
    }

    fn grid(x0: f32, x1: f32, n: usize) -> Vec<Point> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let t = i as f32 / (n - 1) as f32;
                v.push([x0 + (x1 - x0) * t, j as f32 / (n - 1) as f32 * 0.3, 0.0]);
            }
        }
        v
    }

    #[test]
    fn contacts_found_for_touching_parts_and_consistent_at_ground_truth() {
        let a = grid(0.0, 0.5, 20);
        let b = grid(0.505, 1.0, 20);
        let c: Vec<Point> = grid(0.0, 0.5, 20)
            .iter()
            .map(|p| [p[0], p[1], 0.5])
            .collect();
        let poses = [
            Pose::IDENTITY,
            Pose {
                t: [0.2, 0.0, 0.0],
                ..Pose::IDENTITY
            },
            Pose::IDENTITY,
        ];
        // Canonical clouds would be poses⁻¹(shape points); contacts only need the shape frame.
        let parts = vec![a, b, c];
        let cp = contact_points(&parts, &parts, &poses, 0.02);
        let at = |i: usize, j: usize| &cp[(i * 3 + j) * 4..(i * 3 + j) * 4 + 4];
        assert_eq!(at(0, 1)[0], 1.0);
        assert_eq!(at(1, 0)[0], 1.0);
        assert_eq!(at(0, 2)[0], 0.0, "0.5 apart: no contact");
        // T_0(c_01) == T_1(c_10)
        let p0 = poses[0].apply(&[[at(0, 1)[1], at(0, 1)[2], at(0, 1)[3]]])[0];
        let p1 = poses[1].apply(&[[at(1, 0)[1], at(1, 0)[2], at(1, 0)[3]]])[0];
        assert!(dist2(&p0, &p1) < 1e-10);
        assert!(
            (p0[0] - 0.5025).abs() < 1e-4,
            "midpoint of the closest pair, got {p0:?}"
        );
    }

    #[test]
    fn symmetry_of_a_mirrored_cloud_is_found() {
        // An asymmetric half cloud plus its mirror across the plane x = 0.3.
        let half: Vec<Point> = (0..400)
            .map(|i| {
                let t = i as f32 / 400.0;
                [
                    0.35 + 0.4 * t * t,
                    (t * 13.0).sin() * 0.2,
                    (t * 7.0).cos() * 0.1 + t * 0.3,
                ]
            })
            .collect();
        let mut pts = half.clone();
        pts.extend(half.iter().map(|p| [0.6 - p[0], p[1], p[2]]));
        let s = symmetry_plane(&pts);
        assert!(s.residual < 1e-5, "residual {}", s.residual);
        assert!((s.plane.n[0] - 1.0).abs() < 1e-3, "normal {:?}", s.plane.n);
        assert!((s.plane.d + 0.3).abs() < 1e-3, "offset {}", s.plane.d);
    }
}
