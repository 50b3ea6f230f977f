//! Procedural chairs: seat, four legs (square, round or tapered, with optional stretchers) or a
//! star base (column, spokes, casters), a back (solid panel, or frame with vertical or
//! horizontal slats), optional arms. y is up, x left–right (mirror plane x = 0), z front.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngExt};

use super::builder::{Spec, group, leaf, leaf_multi};
use super::primitives::{at, bar, cuboid, cylinder, frustum, rod, transform};
use crate::mesh::TriMesh;

/// Overlap of touching parts, so contacts are unambiguous.
const EMBED: f64 = 0.004;

fn u(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// One random chair with at most `max_parts` leaves.
pub fn chair(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let w = u(rng, 0.40, 0.60);
    let d = u(rng, 0.38, 0.55);
    let t = u(rng, 0.03, 0.07);
    let h = u(rng, 0.40, 0.50);
    let seat_bottom = h - t;

    // Seat: one board, sometimes a board and a cushion (one part, two objs).
    let board = at(cuboid([w / 2.0, t / 2.0, d / 2.0]), [0.0, h - t / 2.0, 0.0]);
    let seat = if rng.random_bool(0.3) {
        let ct = u(rng, 0.02, 0.05);
        let cushion = at(
            cuboid([w / 2.0 - 0.02, ct / 2.0, d / 2.0 - 0.02]),
            [0.0, h + ct / 2.0 - EMBED, 0.0],
        );
        leaf_multi("seat_surface", vec![board, cushion])
    } else {
        leaf("seat_surface", board)
    };
    let seat_top = h;

    let star = rng.random_bool(0.3);
    let base = if star {
        star_base(rng, seat_bottom)
    } else {
        leg_base(rng, w, d, seat_bottom)
    };
    let base_parts = base.leaf_count();

    // Back and arms within the remaining part budget.
    let budget = max_parts.saturating_sub(1 + base_parts);
    let want_arms = rng.random_bool(0.35) && budget >= 5 + 4;
    let back_budget = budget - if want_arms { 4 } else { 0 };
    let back = back(rng, w, d, t, seat_top, back_budget);
    let mut children = vec![
        group("chair_seat", vec![seat]),
        back,
        group("chair_base", vec![base]),
    ];
    if want_arms {
        children.push(arms(rng, w, d, seat_top));
    }
    group("chair", children)
}

fn leg_mesh(kind: u32, s: f64, top: f64, x: f64, z: f64) -> TriMesh {
    let len = top + EMBED;
    let m = match kind {
        0 => cuboid([s, len / 2.0, s]),
        1 => cylinder(s, len, 16),
        _ => frustum(s * 0.6, s, len, 16),
    };
    at(m, [x, len / 2.0, z])
}

fn leg_base(rng: &mut impl Rng, w: f64, d: f64, seat_bottom: f64) -> Spec {
    let kind = rng.random_range(0..3u32);
    let s = u(rng, 0.015, 0.03);
    let inset = u(rng, 0.0, 0.05);
    let (x, z) = (w / 2.0 - inset - s, d / 2.0 - inset - s);
    let corners = [(-x, -z), (x, -z), (-x, z), (x, z)];
    let mut parts: Vec<Spec> = corners
        .iter()
        .map(|&(cx, cz)| leaf("leg", leg_mesh(kind, s, seat_bottom, cx, cz)))
        .collect();
    let sh = u(rng, 0.08, 0.25);
    let b = s * 0.6;
    let stretch = |a: (f64, f64), c: (f64, f64)| {
        leaf("bar_stretcher", bar([a.0, sh, a.1], [c.0, sh, c.1], b))
    };
    match rng.random_range(0..4u32) {
        0 => {}
        1 => {
            // Side bars (left, right) and a middle cross bar.
            parts.push(stretch((-x, -z), (-x, z)));
            parts.push(stretch((x, -z), (x, z)));
            parts.push(stretch((-x, 0.0), (x, 0.0)));
        }
        2 => {
            for (a, c) in [
                ((-x, -z), (-x, z)),
                ((x, -z), (x, z)),
                ((-x, -z), (x, -z)),
                ((-x, z), (x, z)),
            ] {
                parts.push(stretch(a, c));
            }
        }
        _ => {
            parts.push(stretch((-x, -z), (x, -z)));
            parts.push(stretch((-x, z), (x, z)));
        }
    }
    group("regular_leg_base", parts)
}

fn star_base(rng: &mut impl Rng, seat_bottom: f64) -> Spec {
    let n = if rng.random_bool(0.6) { 5 } else { 4 };
    let wheel = u(rng, 0.02, 0.03);
    let hub_y = 2.0 * wheel + 0.03;
    let rc = u(rng, 0.02, 0.035);
    let column = at(
        cylinder(rc, seat_bottom - hub_y + EMBED, 20),
        [0.0, (seat_bottom + hub_y + EMBED) / 2.0, 0.0],
    );
    let len = u(rng, 0.24, 0.32);
    let drop = u(rng, 0.0, 0.03);
    let sb = u(rng, 0.012, 0.02);
    let mut parts = vec![leaf("central_support", column)];
    // Spokes symmetric about x = 0: one points to +z for odd n, pairs at ±45° for n = 4.
    let start = if n == 5 {
        std::f64::consts::FRAC_PI_2
    } else {
        std::f64::consts::FRAC_PI_4
    };
    let ends: Vec<[f64; 3]> = (0..n)
        .map(|k| {
            let a = start + std::f64::consts::TAU * k as f64 / n as f64;
            [len * a.cos(), hub_y - drop, len * a.sin()]
        })
        .collect();
    for e in &ends {
        let inner = [0.0, hub_y, 0.0];
        parts.push(leaf("leg", bar(inner, *e, sb)));
    }
    for e in &ends {
        // A caster: wheel axis along the spoke's tangent, touching the spoke end.
        let tangent = Vector3::new(-e[2], 0.0, e[0]).normalize();
        let pose = Isometry3::from_parts(
            Translation3::new(e[0], wheel, e[2]),
            UnitQuaternion::rotation_between(&Vector3::y(), &tangent)
                .unwrap_or_else(UnitQuaternion::identity),
        );
        let w = transform(&cylinder(wheel, wheel * 0.8, 16), &pose);
        let stem = rod(
            [e[0], wheel, e[2]],
            [e[0], hub_y - drop, e[2]],
            wheel * 0.3,
            8,
        );
        parts.push(leaf_multi("caster", vec![w, stem]));
    }
    group("star_leg_base", parts)
}

/// Rotates a back part about the seat's back edge by the back's tilt.
fn tilt(mesh: TriMesh, pivot: [f64; 3], angle: f64) -> TriMesh {
    let p = Vector3::from(pivot);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -angle);
    let iso = Isometry3::from_parts(Translation3::from(p), rot)
        * Isometry3::translation(-p.x, -p.y, -p.z);
    transform(&mesh, &iso)
}

fn back(rng: &mut impl Rng, w: f64, d: f64, t: f64, seat_top: f64, budget: usize) -> Spec {
    let bh = u(rng, 0.30, 0.55);
    let angle = u(rng, 0.0, 15.0f64.to_radians());
    let bt = u(rng, 0.02, 0.045);
    let z0 = -d / 2.0 + bt / 2.0;
    let pivot = [0.0, seat_top, -d / 2.0];
    let y0 = seat_top - t / 2.0; // back parts start inside the seat
    if budget < 5 || rng.random_bool(0.45) {
        let bw = w * u(rng, 0.85, 1.0);
        let panel = at(
            cuboid([bw / 2.0, (bh + t / 2.0) / 2.0, bt / 2.0]),
            [0.0, y0 + (bh + t / 2.0) / 2.0, z0],
        );
        return group(
            "chair_back",
            vec![leaf("back_surface", tilt(panel, pivot, angle))],
        );
    }
    let p = u(rng, 0.015, 0.03);
    let xp = w / 2.0 - p;
    let top = y0 + bh + t / 2.0;
    let rail_h = u(rng, 0.03, 0.07);
    let post = |x: f64| {
        tilt(
            at(
                cuboid([p, (top - y0) / 2.0, bt / 2.0]),
                [x, (top + y0) / 2.0, z0],
            ),
            pivot,
            angle,
        )
    };
    let rail = tilt(
        at(
            cuboid([xp, rail_h / 2.0, bt / 2.0 * 0.8]),
            [0.0, top - rail_h / 2.0, z0],
        ),
        pivot,
        angle,
    );
    let frame = group(
        "back_frame",
        vec![
            leaf("back_frame_vertical_bar", post(-xp)),
            leaf("back_frame_vertical_bar", post(xp)),
            leaf("back_frame_horizontal_bar", rail),
        ],
    );
    let max_slats = budget.saturating_sub(3).clamp(1, 5);
    let mut slats = Vec::new();
    let sb = u(rng, 0.01, 0.02);
    if rng.random_bool(0.6) {
        let n = rng.random_range(2..=max_slats.max(2)).min(max_slats);
        let (y_lo, y_hi) = (seat_top - EMBED, top - rail_h + EMBED);
        for k in 0..n {
            let x = -xp + 2.0 * xp * (k + 1) as f64 / (n + 1) as f64;
            let m = at(
                cuboid([sb, (y_hi - y_lo) / 2.0, bt / 2.0 * 0.6]),
                [x, (y_hi + y_lo) / 2.0, z0],
            );
            slats.push(leaf("back_surface_vertical_bar", tilt(m, pivot, angle)));
        }
    } else {
        let n = rng.random_range(1..=max_slats.min(4));
        for k in 0..n {
            let y = seat_top + (top - rail_h - seat_top) * (k + 1) as f64 / (n + 1) as f64;
            let m = at(cuboid([xp, sb * 1.5, bt / 2.0 * 0.6]), [0.0, y, z0]);
            slats.push(leaf("back_surface_horizontal_bar", tilt(m, pivot, angle)));
        }
    }
    group("chair_back", vec![frame, group("back_surface", slats)])
}

fn arms(rng: &mut impl Rng, w: f64, d: f64, seat_top: f64) -> Spec {
    let ah = seat_top + u(rng, 0.17, 0.25);
    let a = u(rng, 0.015, 0.03);
    let round = rng.random_bool(0.5);
    let mut parts = Vec::new();
    for side in [-1.0, 1.0] {
        let x = side * (w / 2.0 - a);
        let (zb, zf) = (-d / 2.0, d / 2.0 - u(rng, 0.0, 0.05).min(d / 4.0));
        let horizontal = if round {
            rod([x, ah, zb], [x, ah, zf + a], a, 12)
        } else {
            bar([x, ah, zb], [x, ah, zf + a], a)
        };
        let support = if round {
            rod([x, seat_top - EMBED, zf], [x, ah, zf], a * 0.8, 12)
        } else {
            bar([x, seat_top - EMBED, zf], [x, ah, zf], a * 0.8)
        };
        parts.push(leaf("arm_horizontal_bar", horizontal));
        parts.push(leaf("arm_near_vertical_bar", support));
    }
    group("chair_arm", parts)
}
