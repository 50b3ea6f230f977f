//! Procedural lamps: a base (disc, cone or block, sometimes with a cap), a pole of 1–4
//! segments bending forward in the yz-plane with optional joint balls, and one head (shade,
//! bulb, optional finial) or two mirrored heads on a cross arm. Mirror plane x = 0.

use nalgebra::Vector3;
use rand::{Rng, RngExt};

use super::builder::{Spec, group, leaf};
use super::primitives::{at, cuboid, cylinder, frustum, rod, sphere, torus};
use crate::mesh::TriMesh;

const EMBED: f64 = 0.003;

fn u(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// One random lamp.
pub fn lamp(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let floor = rng.random_bool(0.35);
    let scale = if floor {
        u(rng, 1.2, 1.8)
    } else {
        u(rng, 0.35, 0.6)
    };
    let (base_parts, pole_start) = lamp_base(rng, scale);

    let twin = rng.random_bool(0.25);
    let head_parts = if twin { 2 * 3 + 1 } else { 3 };
    let max_segments = max_parts
        .saturating_sub(base_parts.len() + head_parts)
        .clamp(1, 4);
    let n_seg = rng.random_range(1..=max_segments);
    let joints = n_seg > 1
        && rng.random_bool(0.5)
        && base_parts.len() + head_parts + 2 * n_seg - 1 <= max_parts;
    let pr = u(rng, 0.006, 0.014) * scale.max(0.8);
    let total = scale * u(rng, 0.7, 0.95);
    let mut p = Vector3::new(0.0, pole_start - EMBED, 0.0);
    let mut heading = 0.0f64; // angle from +y towards +z
    let mut pole = Vec::new();
    for k in 0..n_seg {
        if k > 0 {
            heading += u(rng, -0.2, 0.7);
        }
        let len = total / n_seg as f64;
        let dir = Vector3::new(0.0, heading.cos(), heading.sin());
        let q = p + dir * (len + EMBED);
        pole.push(leaf("lamp_pole", rod(p.into(), q.into(), pr, 12)));
        p = q - dir * EMBED;
        if joints && k + 1 < n_seg {
            pole.push(leaf("lamp_joint", at(sphere(pr * 1.8, 12), p.into())));
        }
    }
    let sr = u(rng, 0.08, 0.2) * scale.clamp(0.8, 1.2);
    let sh = u(rng, 0.08, 0.2) * scale.clamp(0.8, 1.2);
    let finial_torus = rng.random_bool(0.5);
    let head = |centre: Vector3<f64>, parts: &mut Vec<Spec>| {
        lamp_head(centre, sr, sh, finial_torus, parts)
    };
    let mut heads = Vec::new();
    if twin {
        let arm = u(rng, 0.15, 0.3) * scale.max(0.8);
        let y = p.y;
        heads.push(leaf("lamp_arm", rod([-arm, y, p.z], [arm, y, p.z], pr, 12)));
        for side in [-1.0, 1.0] {
            let c = Vector3::new(side * arm, y - sh / 2.0 + EMBED, p.z);
            head(c, &mut heads);
        }
    } else {
        let c = Vector3::new(0.0, p.y + sh / 2.0 - sh * 0.3, p.z);
        head(c, &mut heads);
    }
    group(
        "lamp",
        vec![
            group("lamp_base", base_parts),
            group("lamp_body", vec![group("lamp_pole_group", pole)]),
            group("lamp_unit", vec![group("lamp_head", heads)]),
        ],
    )
}

/// The base (a disc, a cone or a block, sometimes with a collar) of a lamp of size `scale`;
/// returns its parts and the height where the pole starts.
fn lamp_base(rng: &mut impl Rng, scale: f64) -> (Vec<Spec>, f64) {
    let rb = u(rng, 0.06, 0.12) * scale.max(0.8);
    let bh = u(rng, 0.015, 0.04) * scale.max(0.8);
    let base_mesh: TriMesh = match rng.random_range(0..3u32) {
        0 => at(cylinder(rb, bh, 32), [0.0, bh / 2.0, 0.0]),
        1 => at(frustum(rb, rb * 0.5, bh * 1.5, 32), [0.0, bh * 0.75, 0.0]),
        _ => at(cuboid([rb, bh / 2.0, rb * 0.8]), [0.0, bh / 2.0, 0.0]),
    };
    let base_top = crate::geometry::bbox(&base_mesh.vertices).1[1] as f64;
    let mut base_parts = vec![leaf("lamp_base_part", base_mesh)];
    let mut pole_start = base_top;
    if rng.random_bool(0.3) {
        let ch = bh * 0.6;
        base_parts.push(leaf(
            "lamp_base_part",
            at(
                cylinder(rb * 0.35, ch, 24),
                [0.0, base_top + ch / 2.0 - EMBED, 0.0],
            ),
        ));
        pole_start = base_top + ch - EMBED;
    }
    (base_parts, pole_start)
}

/// One head centred at `centre`: shade, bulb and finial (a torus or a ball).
fn lamp_head(centre: Vector3<f64>, sr: f64, sh: f64, finial_torus: bool, parts: &mut Vec<Spec>) {
    let shade_top = centre.y + sh / 2.0;
    parts.push(leaf(
        "lamp_shade",
        at(frustum(sr, sr * 0.55, sh, 32), centre.into()),
    ));
    parts.push(leaf(
        "light_bulb",
        at(
            sphere(sr * 0.35, 16),
            [centre.x, centre.y - sh * 0.25, centre.z],
        ),
    ));
    if finial_torus {
        parts.push(leaf(
            "lamp_finial",
            at(
                torus(sr * 0.3, sr * 0.06, 24, 8),
                [centre.x, shade_top, centre.z],
            ),
        ));
    } else {
        parts.push(leaf(
            "lamp_finial",
            at(
                sphere(sr * 0.12, 12),
                [centre.x, shade_top + sr * 0.1, centre.z],
            ),
        ));
    }
}
