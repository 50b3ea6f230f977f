//! Tables and desks of the second generator: splayed or tapered legs with aprons and a lower
//! shelf, desks on side panels with a modesty panel and a drawer unit, trestles and leg frames,
//! round tops on a pedestal or on three or four legs, low coffee tables.

use nalgebra::UnitQuaternion;
use rand::{Rng, RngExt};

use super::{EMBED, Parts, board, member, merged, u};
use crate::synth::builder::Spec;
use crate::synth::primitives::{at, cylinder};

/// One random table or desk of at most `max_parts` parts.
pub fn table(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let style = rng.random_range(0..100u32);
    let low = rng.random_bool(0.3);
    let h = if low {
        u(rng, 0.35, 0.5)
    } else {
        u(rng, 0.68, 0.78)
    };
    let w = u(rng, 0.6, 1.6);
    let d = u(rng, 0.4, 0.9).min(w);
    let t = u(rng, 0.018, 0.06);
    let under = h - t;
    let id = UnitQuaternion::identity();
    let mut parts = Parts::default();
    let round = style >= 85;
    if round {
        parts.add("top", at(cylinder(d / 2.0, t, 40), [0.0, h - t / 2.0, 0.0]));
    } else {
        parts.add(
            "top",
            board([w / 2.0, t / 2.0, d / 2.0], [0.0, h - t / 2.0, 0.0], id),
        );
    }
    let (lw, taper, round_legs) = super::leg_style(rng, 0.015, 0.04);
    let top_y = under + EMBED;
    match style {
        // Four legs, splayed or straight, with aprons, a lower shelf or stretchers.
        0..=44 => {
            let inset = u(rng, 0.0, 0.1);
            let (x, z) = (w / 2.0 - inset - lw, d / 2.0 - inset - lw);
            let splay = if rng.random_bool(0.5) {
                u(rng, 0.0, 12.0f64).to_radians().tan() * under
            } else {
                0.0
            };
            let (tops, feet) = super::corner_legs(x, z, top_y, splay, splay * d / w, splay * d / w);
            for (tp, ft) in tops.iter().zip(&feet) {
                parts.add("leg", member(*ft, *tp, lw * taper, lw, round_legs));
            }
            let ah = u(rng, 0.04, 0.12);
            let apron = |a: usize, b: usize| {
                let y = under - ah / 2.0 + EMBED;
                let s = |p: [f64; 3], f: [f64; 3]| {
                    let k = (p[1] - y) / (p[1] - f[1]);
                    [p[0] + k * (f[0] - p[0]), y, p[2] + k * (f[2] - p[2])]
                };
                (s(tops[a], feet[a]), s(tops[b], feet[b]))
            };
            let aprons: &[(usize, usize)] = match rng.random_range(0..3u32) {
                0 => &[],
                1 => &[(0, 1), (2, 3)],
                _ => &[(0, 1), (2, 3), (0, 2), (1, 3)],
            };
            for &(a, b) in aprons {
                let (p, q) = apron(a, b);
                parts.add("apron", member(p, q, ah / 2.0, ah / 2.0, false));
            }
            let sy = u(rng, 0.06, 0.2).min(under * 0.4);
            if rng.random_bool(0.35) {
                let k = (top_y - sy) / top_y;
                let (sx, sz) = (x + k * splay, z + k * splay * d / w);
                parts.add("shelf", board([sx, 0.01, sz], [0.0, sy, 0.0], id));
            } else if rng.random_bool(0.4) {
                let k = (top_y - sy) / top_y;
                for sxn in [-1.0, 1.0] {
                    let xx = sxn * (x + k * splay);
                    let zz = z + k * splay * d / w;
                    parts.add(
                        "stretcher",
                        member([xx, sy, -zz], [xx, sy, zz], lw * 0.5, lw * 0.5, round_legs),
                    );
                }
            }
        }
        // A desk on side panels, with a modesty panel and sometimes a drawer unit.
        45..=64 => {
            let pt = u(rng, 0.012, 0.03);
            let x = w / 2.0 - pt - u(rng, 0.0, 0.05);
            for sx in [-1.0, 1.0] {
                parts.add(
                    "side_panel",
                    board(
                        [pt, under / 2.0 + EMBED, d / 2.0 * u(rng, 0.85, 1.0)],
                        [sx * x, under / 2.0, 0.0],
                        id,
                    ),
                );
            }
            if rng.random_bool(0.7) {
                let mh = u(rng, 0.15, under * 0.6);
                parts.add(
                    "modesty_panel",
                    board(
                        [x - pt, mh / 2.0, 0.008],
                        [0.0, under - mh / 2.0, -d / 2.0 + 0.05],
                        id,
                    ),
                );
            }
            if rng.random_bool(0.5) {
                // A drawer unit under one side: its side, bottom and a drawer front.
                let dw = u(rng, 0.3, 0.45).min(w * 0.4);
                let dh = u(rng, 0.12, 0.2);
                let x_in = x - pt - dw;
                parts.add(
                    "drawer_side",
                    board(
                        [pt * 0.8, dh / 2.0, d / 2.0 * 0.85],
                        [x_in, under - dh / 2.0, 0.0],
                        id,
                    ),
                );
                parts.add(
                    "drawer_bottom",
                    board(
                        [dw / 2.0, 0.008, d / 2.0 * 0.85],
                        [x_in + dw / 2.0, under - dh, 0.0],
                        id,
                    ),
                );
                parts.add(
                    "drawer_front",
                    board(
                        [dw / 2.0, dh / 2.0, 0.01],
                        [x_in + dw / 2.0, under - dh / 2.0, d / 2.0 * 0.85],
                        id,
                    ),
                );
            }
        }
        // Trestles or leg frames: two frames of one part each and a stretcher.
        65..=84 => {
            let x = w / 2.0 - u(rng, 0.05, 0.2);
            let z = d / 2.0 - u(rng, 0.03, 0.1);
            let a_frame = rng.random_bool(0.4);
            for sx in [-1.0, 1.0] {
                let xx = sx * x;
                let frame = if a_frame {
                    merged(vec![
                        member([xx, 0.0, -z], [xx, top_y, -z * 0.3], lw, lw, false),
                        member([xx, 0.0, z], [xx, top_y, z * 0.3], lw, lw, false),
                        member(
                            [xx, top_y - lw, -z * 0.4],
                            [xx, top_y - lw, z * 0.4],
                            lw,
                            lw,
                            false,
                        ),
                    ])
                } else {
                    merged(vec![
                        member([xx, 0.0, -z], [xx, 0.0, z], lw, lw, false),
                        member(
                            [xx, 0.0, 0.0],
                            [xx, top_y, 0.0],
                            lw * 1.5,
                            lw * 1.5,
                            round_legs,
                        ),
                        member(
                            [xx, top_y - lw, -z * 0.8],
                            [xx, top_y - lw, z * 0.8],
                            lw,
                            lw,
                            false,
                        ),
                    ])
                };
                parts.add("leg_frame", frame);
            }
            let y = u(rng, 0.12, under * 0.6);
            parts.add(
                "stretcher",
                member([-x, y, 0.0], [x, y, 0.0], lw * 0.8, lw * 0.8, round_legs),
            );
        }
        // Round tops: a pedestal with feet, or three or four splayed legs.
        _ => {
            if rng.random_bool(0.5) {
                let rc = u(rng, 0.03, 0.07);
                parts.add(
                    "column",
                    member(
                        [0.0, 0.04, 0.0],
                        [0.0, top_y, 0.0],
                        rc,
                        rc * u(rng, 0.6, 1.0),
                        true,
                    ),
                );
                let n = if rng.random_bool(0.5) { 3 } else { 4 };
                let len = u(rng, 0.2, 0.35).min(d / 2.0);
                for k in 0..n {
                    let a = std::f64::consts::TAU * k as f64 / n as f64 + 0.3;
                    parts.add(
                        "foot",
                        member(
                            [0.0, 0.04, 0.0],
                            [len * a.cos(), 0.0, len * a.sin()],
                            0.02,
                            0.015,
                            false,
                        ),
                    );
                }
            } else {
                let n = if rng.random_bool(0.5) { 3 } else { 4 };
                let r_top = d / 2.0 * u(rng, 0.5, 0.8);
                let r_foot = r_top + u(rng, 0.0, 0.12);
                for k in 0..n {
                    let a = std::f64::consts::TAU * k as f64 / n as f64 + 0.3;
                    parts.add(
                        "leg",
                        member(
                            [r_foot * a.cos(), 0.0, r_foot * a.sin()],
                            [r_top * a.cos(), top_y, r_top * a.sin()],
                            lw * taper,
                            lw,
                            round_legs,
                        ),
                    );
                }
            }
        }
    }
    parts.finish("table", rng, max_parts)
}
