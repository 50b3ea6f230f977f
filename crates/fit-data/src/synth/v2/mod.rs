//! The second generator (`fit-data synth --generator v2`): furniture built the way real
//! flat-pack furniture is, measured against real IKEA models in `docs/data.md`.
//!
//! What it adds to the first generator (which stays as it was, byte for byte, for the tables
//! that use it):
//! - **continuous part rotations**: splayed and raked legs, reclined backs, tilted seats, angled
//!   arm supports and stretchers that follow the legs;
//! - **tapered and bent members**: legs thinner at the foot, back legs that run on up as back
//!   posts (one part of two straight pieces);
//! - **frames and panels**: side frames (two legs and a rail as one part), crossed legs, side
//!   panels, aprons, rails, slats, shelves, backs, doors and drawers;
//! - a **storage** category (bookcases, cabinets, open shelving, cube shelves, TV units, boxes);
//! - **asymmetry**: every part is moved and turned a little on its own (up to
//!   [`JITTER_DEGREES`] and [`JITTER_SHIFT`] of the item's size), so no item is an exact mirror
//!   image and identical parts stand a little differently, as hand-assembled furniture does;
//! - fewer parts an item (3–14 as in real furniture, against 4–20).
//!
//! Identical parts are separate meshes of one shape, sampled independently by preparation, as
//! in PartNet. y is up, x left–right, z to the front; every shape is in metres-like units.

pub mod chair;
pub mod storage;
pub mod table;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};

use super::primitives::{cuboid, frustum, transform, y_to};
use crate::mesh::TriMesh;

/// Overlap of touching parts, so contacts are unambiguous (as in the first generator).
pub const EMBED: f64 = 0.004;

/// Largest turn of a part's jitter, degrees.
pub const JITTER_DEGREES: f64 = 2.0;

/// Largest move of a part's jitter, as a share of the item's largest dimension.
pub const JITTER_SHIFT: f64 = 0.006;

/// A uniform draw in `[lo, hi)`.
pub fn u(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// The four corners' signs `(x, z)`: back left, back right, front left, front right.
pub const CORNERS: [(f64, f64); 4] = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)];

/// Four legs' tops at `(±x, top_y, ±z)` ([`CORNERS`] order) and their feet on the floor, moved
/// out by `splay` sideways, `back` backwards (back legs) and `front` forwards (front legs).
pub fn corner_legs(
    x: f64,
    z: f64,
    top_y: f64,
    splay: f64,
    back: f64,
    front: f64,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let tops = CORNERS
        .iter()
        .map(|&(sx, sz)| [sx * x, top_y, sz * z])
        .collect();
    let feet = CORNERS
        .iter()
        .map(|&(sx, sz)| {
            let out = if sz < 0.0 { back } else { front };
            [sx * (x + splay), 0.0, sz * (z + out)]
        })
        .collect();
    (tops, feet)
}

/// One item's leg style: half-width in `[lo, hi)`, taper (foot over top half-width: 1, or in
/// `[0.5, 0.9)` for half the items) and whether the legs are round (35 %).
pub fn leg_style(rng: &mut impl Rng, lo: f64, hi: f64) -> (f64, f64, bool) {
    let lw = u(rng, lo, hi);
    let taper = if rng.random_bool(0.5) {
        u(rng, 0.5, 0.9)
    } else {
        1.0
    };
    (lw, taper, rng.random_bool(0.35))
}

/// A straight member from `a` to `b` whose section tapers from half-width `wa` at `a` to `wb`
/// at `b`: square (faces along the frame's axes as far as the direction allows) or round.
pub fn member(a: [f64; 3], b: [f64; 3], wa: f64, wb: f64, round: bool) -> TriMesh {
    let (va, vb) = (Vector3::from(a), Vector3::from(b));
    let d = vb - va;
    let mesh = if round {
        frustum(wa, wb, d.norm(), 16)
    } else {
        // A four-sided frustum has its corners on the axes; a quarter-eighth turn puts its
        // faces there instead, and the radius of a square of half-width w is w·√2.
        let m = frustum(
            wa * std::f64::consts::SQRT_2,
            wb * std::f64::consts::SQRT_2,
            d.norm(),
            4,
        );
        transform(
            &m,
            &Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_4),
            ),
        )
    };
    transform(
        &mesh,
        &Isometry3::from_parts(Translation3::from((va + vb) / 2.0), y_to(d)),
    )
}

/// A board of half extents `h`, turned by `rot` about its centre, at `centre`.
pub fn board(h: [f64; 3], centre: [f64; 3], rot: UnitQuaternion<f64>) -> TriMesh {
    transform(
        &cuboid(h),
        &Isometry3::from_parts(Translation3::new(centre[0], centre[1], centre[2]), rot),
    )
}

/// A turn of `deg` degrees about the x axis (positive: the top leans to −z, backwards).
pub fn recline(deg: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -deg.to_radians())
}

/// Turns `mesh` by `rot` about `pivot`.
pub fn turn_about(mesh: &TriMesh, pivot: [f64; 3], rot: UnitQuaternion<f64>) -> TriMesh {
    let p = Vector3::from(pivot);
    let iso = Isometry3::from_parts(Translation3::from(p), rot)
        * Isometry3::translation(-p.x, -p.y, -p.z);
    transform(mesh, &iso)
}

/// Several meshes as one (a part made of pieces: a side frame, a bent post).
pub fn merged(meshes: Vec<TriMesh>) -> TriMesh {
    let mut out = TriMesh::default();
    for m in &meshes {
        out.append(m);
    }
    out
}

/// Moves and turns a part a little about its own centre: a turn of at most
/// [`JITTER_DEGREES`] about a random axis and a move of at most [`JITTER_SHIFT`] × `size`.
pub fn jitter(mesh: TriMesh, rng: &mut impl Rng, size: f64) -> TriMesh {
    let axis = Vector3::new(u(rng, -1.0, 1.0), u(rng, -1.0, 1.0), u(rng, -1.0, 1.0));
    let angle = u(rng, 0.0, JITTER_DEGREES).to_radians();
    let rot = match nalgebra::Unit::try_new(axis, 1e-6) {
        Some(a) => UnitQuaternion::from_axis_angle(&a, angle),
        None => UnitQuaternion::identity(),
    };
    let s = JITTER_SHIFT * size;
    let shift = [u(rng, -s, s), u(rng, -s, s), u(rng, -s, s)];
    let (lo, hi) = crate::geometry::bbox(&mesh.vertices);
    let c = [
        0.5 * (lo[0] + hi[0]) as f64,
        0.5 * (lo[1] + hi[1]) as f64,
        0.5 * (lo[2] + hi[2]) as f64,
    ];
    let turned = turn_about(&mesh, c, rot);
    super::primitives::at(turned, shift)
}

/// The parts of an item as they are built: `(label, mesh)` in order, the first ones kept when
/// the item has more than its budget.
#[derive(Default)]
pub struct Parts {
    parts: Vec<(String, TriMesh)>,
}

impl Parts {
    /// Adds a part.
    pub fn add(&mut self, label: &str, mesh: TriMesh) {
        self.parts.push((label.to_string(), mesh));
    }

    /// Number of parts so far.
    pub fn len(&self) -> usize {
        self.parts.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.parts.is_empty()
    }

    /// The item: at most `max_parts` parts, each jittered on its own, under one root named
    /// `root`, each part its own leaf (one obj).
    pub fn finish(self, root: &str, rng: &mut impl Rng, max_parts: usize) -> super::builder::Spec {
        let all: Vec<crate::Point> = self
            .parts
            .iter()
            .flat_map(|(_, m)| m.vertices.iter().copied())
            .collect();
        let (lo, hi) = crate::geometry::bbox(&all);
        let size = (0..3).map(|k| (hi[k] - lo[k]) as f64).fold(0.0, f64::max);
        let leaves = self
            .parts
            .into_iter()
            .take(max_parts)
            .map(|(label, mesh)| super::builder::leaf(&label, jitter(mesh, rng, size)))
            .collect();
        super::builder::group(root, leaves)
    }
}

/// Builds item `index` of `category` with this generator (deterministic for `rng`).
pub fn build(category: &str, rng: &mut impl Rng, max_parts: usize) -> Option<super::builder::Spec> {
    match category {
        "chair" => Some(chair::chair(rng, max_parts)),
        "table" => Some(table::table(rng, max_parts)),
        "storage" => Some(storage::storage(rng, max_parts)),
        _ => None,
    }
}

/// The categories this generator knows.
pub const CATEGORIES: [&str; 3] = ["chair", "table", "storage"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_member_runs_from_end_to_end_with_its_taper() {
        let m = member([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 0.1, 0.05, false);
        let (lo, hi) = crate::geometry::bbox(&m.vertices);
        assert!((lo[1] - 0.0).abs() < 1e-6 && (hi[1] - 1.0).abs() < 1e-6);
        // Square section, faces on the axes: half-width 0.1 at the bottom.
        assert!(
            (hi[0] - 0.1).abs() < 1e-5 && (lo[2] + 0.1).abs() < 1e-5,
            "{lo:?} {hi:?}"
        );
        let top: Vec<_> = m.vertices.iter().filter(|v| v[1] > 0.99).collect();
        assert!(top.iter().all(|v| v[0].abs() <= 0.05 + 1e-5));
        assert_eq!(m.validate(), Ok(()));
    }

    #[test]
    fn jitter_is_a_small_rigid_motion() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let m = cuboid([0.3, 0.1, 0.02]);
        let j = jitter(m.clone(), &mut rng, 1.0);
        // Edge lengths kept, every vertex moved by at most the turn and the shift allow.
        let d = |a: &[f32; 3], b: &[f32; 3]| crate::geometry::dist2(a, b).sqrt();
        for f in &m.faces {
            let (a, b) = (f[0] as usize, f[1] as usize);
            assert!(
                (d(&m.vertices[a], &m.vertices[b]) - d(&j.vertices[a], &j.vertices[b])).abs()
                    < 1e-5
            );
        }
        let bound = 0.32 * JITTER_DEGREES.to_radians() + JITTER_SHIFT * 3f64.sqrt() + 1e-5;
        for (a, b) in m.vertices.iter().zip(&j.vertices) {
            assert!((d(a, b) as f64) <= bound);
        }
    }
}
