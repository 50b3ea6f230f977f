//! Procedural tables: a rectangular or round top (sometimes board + edge band), on four legs
//! with aprons and an optional shelf or stretchers, on a pedestal (column with a disc or feet),
//! or on trestles. y is up, mirror plane x = 0.

use rand::{Rng, RngExt};

use super::builder::{Spec, group, leaf, leaf_multi};
use super::primitives::{at, bar, cuboid, cylinder, frustum};
use crate::mesh::TriMesh;

const EMBED: f64 = 0.004;

fn u(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// One random table.
pub fn table(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let round = rng.random_bool(0.25);
    let w = u(rng, 0.8, 1.6);
    let d = if round { w } else { u(rng, 0.5, 0.9).min(w) };
    let t = u(rng, 0.02, 0.06);
    let h = u(rng, 0.65, 0.78);
    let under = h - t;
    let board: TriMesh = if round {
        at(cylinder(w / 2.0, t, 40), [0.0, h - t / 2.0, 0.0])
    } else {
        at(cuboid([w / 2.0, t / 2.0, d / 2.0]), [0.0, h - t / 2.0, 0.0])
    };
    let top = if !round && rng.random_bool(0.25) {
        // Board plus an edge band under its rim: one part, two objs.
        let band = at(
            cuboid([w / 2.0 - 0.01, 0.015, d / 2.0 - 0.01]),
            [0.0, under - 0.015 + EMBED, 0.0],
        );
        leaf_multi("board", vec![board, band])
    } else {
        leaf("board", board)
    };
    let kind = rng.random_range(0..100u32);
    let base = if kind < 60 || round && kind < 70 {
        leg_base(rng, w, d, under, round, max_parts - 1)
    } else if kind < 85 {
        pedestal(rng, w, under)
    } else {
        trestle(rng, w, d, under)
    };
    group(
        "table",
        vec![
            group("tabletop", vec![group("tabletop_surface", vec![top])]),
            group("table_base", vec![base]),
        ],
    )
}

fn leg_base(rng: &mut impl Rng, w: f64, d: f64, under: f64, round: bool, budget: usize) -> Spec {
    let s = u(rng, 0.02, 0.04);
    let (x, z) = if round {
        let r = w / 2.0 * std::f64::consts::FRAC_1_SQRT_2 - s - 0.03;
        (r, r)
    } else {
        (
            w / 2.0 - s - u(rng, 0.01, 0.08),
            d / 2.0 - s - u(rng, 0.01, 0.08),
        )
    };
    let len = under + EMBED;
    let shape = rng.random_range(0..3u32); // one leg style per table keeps the legs identical
    let corners = [(-x, -z), (x, -z), (-x, z), (x, z)];
    let mut parts: Vec<Spec> = corners
        .iter()
        .map(|&(cx, cz)| {
            let m = match shape {
                0 => cuboid([s, len / 2.0, s]),
                1 => cylinder(s, len, 16),
                _ => frustum(s * 0.6, s, len, 16),
            };
            leaf("leg", at(m, [cx, len / 2.0, cz]))
        })
        .collect();
    let ah = u(rng, 0.05, 0.12);
    let at_ = s * 0.5;
    let apron = |a: [f64; 3], b: [f64; 3]| {
        let len = ((b[0] - a[0]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let m = cuboid(if (b[0] - a[0]).abs() > 1e-9 {
            [len / 2.0, ah / 2.0, at_]
        } else {
            [at_, ah / 2.0, len / 2.0]
        });
        at(
            m,
            [
                (a[0] + b[0]) / 2.0,
                under - ah / 2.0 + EMBED,
                (a[2] + b[2]) / 2.0,
            ],
        )
    };
    match rng.random_range(0..3u32) {
        0 => {}
        1 => {
            parts.push(leaf("apron", apron([-x, 0.0, -z], [x, 0.0, -z])));
            parts.push(leaf("apron", apron([-x, 0.0, z], [x, 0.0, z])));
        }
        _ => {
            parts.push(leaf("apron", apron([-x, 0.0, -z], [x, 0.0, -z])));
            parts.push(leaf("apron", apron([-x, 0.0, z], [x, 0.0, z])));
            parts.push(leaf("apron", apron([-x, 0.0, -z], [-x, 0.0, z])));
            parts.push(leaf("apron", apron([x, 0.0, -z], [x, 0.0, z])));
        }
    }
    let low = u(rng, 0.08, 0.25);
    match rng.random_range(0..3u32) {
        0 => {}
        1 if parts.len() < budget => {
            let shelf = at(cuboid([x + s * 0.5, 0.01, z + s * 0.5]), [0.0, low, 0.0]);
            parts.push(leaf("shelf", shelf));
        }
        _ if parts.len() + 2 <= budget => {
            parts.push(leaf(
                "bar_stretcher",
                bar([-x, low, -z], [-x, low, z], s * 0.5),
            ));
            parts.push(leaf(
                "bar_stretcher",
                bar([x, low, -z], [x, low, z], s * 0.5),
            ));
        }
        _ => {}
    }
    group("regular_leg_base", parts)
}

fn pedestal(rng: &mut impl Rng, w: f64, under: f64) -> Spec {
    let rc = u(rng, 0.04, 0.08);
    let foot_h = u(rng, 0.02, 0.05);
    let column = at(
        cylinder(rc, under - foot_h + 2.0 * EMBED, 24),
        [0.0, (under + foot_h) / 2.0, 0.0],
    );
    let mut parts = vec![leaf("central_support", column)];
    if rng.random_bool(0.5) {
        let rb = u(rng, 0.2, 0.35).min(w / 2.0);
        parts.push(leaf(
            "base_plate",
            at(frustum(rb, rb * 0.8, foot_h, 32), [0.0, foot_h / 2.0, 0.0]),
        ));
    } else {
        let len = u(rng, 0.25, 0.4).min(w / 2.0);
        for k in 0..4 {
            let a = std::f64::consts::FRAC_PI_4 + std::f64::consts::FRAC_PI_2 * k as f64;
            parts.push(leaf(
                "foot",
                bar(
                    [0.0, foot_h / 2.0, 0.0],
                    [len * a.cos(), foot_h / 2.0, len * a.sin()],
                    foot_h / 2.0,
                ),
            ));
        }
    }
    group("pedestal_base", parts)
}

fn trestle(rng: &mut impl Rng, w: f64, d: f64, under: f64) -> Spec {
    let pt = u(rng, 0.02, 0.05);
    let x = w / 2.0 - pt - u(rng, 0.03, 0.15);
    let foot_h = u(rng, 0.03, 0.05);
    let side = |sx: f64| {
        at(
            cuboid([pt, (under - foot_h + EMBED) / 2.0, d / 2.0 * 0.6]),
            [sx, (under + foot_h + EMBED) / 2.0, 0.0],
        )
    };
    let foot = |sx: f64| {
        at(
            cuboid([pt * 1.5, foot_h / 2.0, d / 2.0 * 0.9]),
            [sx, foot_h / 2.0, 0.0],
        )
    };
    let bar_y = u(rng, 0.15, 0.35);
    let parts = vec![
        leaf("vertical_side_panel", side(-x)),
        leaf("vertical_side_panel", side(x)),
        leaf("foot", foot(-x)),
        leaf("foot", foot(x)),
        leaf(
            "bar_stretcher",
            bar([-x, bar_y, 0.0], [x, bar_y, 0.0], 0.02),
        ),
    ];
    group("drawer_base", parts)
}
