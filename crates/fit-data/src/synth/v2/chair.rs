//! Chairs and stools of the second generator: splayed, raked and tapered legs, back legs that
//! run on up as back posts, side frames and side panels, aprons, stretchers, reclined backs of
//! one panel or of rails and slats, optional arms.

use rand::{Rng, RngExt};

use super::{EMBED, Parts, board, member, merged, recline, u};
use crate::synth::builder::Spec;
use nalgebra::UnitQuaternion;

/// The point at height `y` on the line from `top` to `foot` (for stretchers between legs).
fn along(top: [f64; 3], foot: [f64; 3], y: f64) -> [f64; 3] {
    let s = ((top[1] - y) / (top[1] - foot[1]).max(1e-9)).clamp(0.0, 1.0);
    [
        top[0] + s * (foot[0] - top[0]),
        y,
        top[2] + s * (foot[2] - top[2]),
    ]
}

/// A member of half-width `w` between legs `a` and `b` (their lines from top to foot) at
/// height `y`: a rail, an apron, a stretcher.
fn between(
    tops: &[[f64; 3]],
    feet: &[[f64; 3]],
    a: usize,
    b: usize,
    y: f64,
    w: f64,
    round: bool,
) -> crate::mesh::TriMesh {
    member(
        along(tops[a], feet[a], y),
        along(tops[b], feet[b], y),
        w,
        w,
        round,
    )
}

/// One random chair (or stool) of at most `max_parts` parts.
pub fn chair(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let w = u(rng, 0.38, 0.56);
    let d = u(rng, 0.36, 0.52);
    let h = u(rng, 0.40, 0.48);
    let t = u(rng, 0.015, 0.05);
    let seat_tilt = u(rng, 0.0, 4.0);
    let style = rng.random_range(0..100u32);
    let mut parts = Parts::default();
    let seat_y = h - t / 2.0;
    let stool = style >= 85;
    if stool && rng.random_bool(0.5) {
        let r = u(rng, 0.15, 0.22);
        parts.add(
            "seat",
            super::super::primitives::at(
                super::super::primitives::cylinder(r, t, 32),
                [0.0, seat_y, 0.0],
            ),
        );
    } else {
        parts.add(
            "seat",
            board(
                [w / 2.0, t / 2.0, d / 2.0],
                [0.0, seat_y, 0.0],
                recline(seat_tilt),
            ),
        );
    }
    let under = h - t;
    let (lw, taper, round) = super::leg_style(rng, 0.012, 0.028);
    let inset = u(rng, 0.0, 0.04);
    let (x, z) = (w / 2.0 - inset - lw, d / 2.0 - inset - lw);
    // Splay (feet outwards) and rake (back feet backwards, front feet forwards).
    // Straight legs stay common: real chairs have both.
    let angled = rng.random_bool(0.6);
    let splay = if angled {
        u(rng, 0.0, 10.0f64).to_radians().tan() * under
    } else {
        0.0
    };
    let rake_back = if angled {
        u(rng, 0.0, 14.0f64).to_radians().tan() * under
    } else {
        0.0
    };
    let rake_front = if angled {
        u(rng, 0.0, 6.0f64).to_radians().tan() * under
    } else {
        0.0
    };
    let top_y = under + EMBED;
    let corners = super::CORNERS;
    let (tops, feet) = super::corner_legs(x, z, top_y, splay, rake_back, rake_front);
    let back_h = u(rng, 0.28, 0.50);
    let back_angle = u(rng, 4.0, 20.0);
    let back_z = -d / 2.0 + lw;
    // The seat's back, the same for every style that has one.
    let add_back = |rng: &mut _, parts: &mut Parts| {
        back(
            rng,
            parts,
            w,
            back_z,
            top_y - t / 2.0,
            back_h,
            back_angle,
            lw,
        )
    };
    let style = if stool { 9 } else { style * 5 / 85 };
    match style {
        // Four separate legs; back below.
        0 | 1 => {
            for (k, (tp, ft)) in tops.iter().zip(&feet).enumerate() {
                // With back legs that run on up (style 1), the back corners' legs come below.
                if style == 0 || corners[k].1 > 0.0 {
                    parts.add("leg", member(*ft, *tp, lw * taper, lw, round));
                }
            }
            if style == 1 {
                // Back legs go on up as back posts: back foot → seat → reclined top, one part.
                let lean = back_angle.to_radians();
                for sx in [-1.0, 1.0] {
                    let knee = [sx * x, top_y, -z];
                    let top = [
                        sx * x,
                        top_y + back_h * lean.cos(),
                        -z - back_h * lean.sin(),
                    ];
                    let foot = [sx * (x + splay), 0.0, -(z + rake_back)];
                    parts.add(
                        "back_leg",
                        merged(vec![
                            member(foot, knee, lw * taper, lw, round),
                            member(knee, top, lw, lw * 0.9, round),
                        ]),
                    );
                }
                let rails = rng.random_range(1..=3usize);
                for k in 0..rails {
                    let f = 1.0 - k as f64 * u(rng, 0.18, 0.3);
                    let y = top_y + back_h * f * lean.cos() - 0.03;
                    let zz = -z - back_h * f * lean.sin();
                    let rh = u(rng, 0.02, 0.06);
                    parts.add(
                        "back_rail",
                        board([x, rh / 2.0, lw * 0.6], [0.0, y, zz], recline(back_angle)),
                    );
                }
            } else {
                add_back(rng, &mut parts);
            }
            aprons_and_stretchers(rng, &mut parts, &tops, &feet, under, lw);
            if rng.random_bool(0.25) {
                arms(rng, &mut parts, x, d, h, lw);
            }
        }
        // Side frames: front leg, back leg and side rail as one part each side.
        2 => {
            let crossed = rng.random_bool(0.3);
            for sx in [-1.0, 1.0] {
                let (front_top, back_top) = ([sx * x, top_y, z], [sx * x, top_y, -z]);
                let (front_foot, back_foot) = (
                    [sx * (x + splay), 0.0, z + rake_front],
                    [sx * (x + splay), 0.0, -(z + rake_back)],
                );
                let frame = if crossed {
                    // An X: each member from a foot to the opposite top.
                    merged(vec![
                        member(front_foot, back_top, lw, lw, false),
                        member(back_foot, front_top, lw, lw, false),
                    ])
                } else {
                    let ry = u(rng, 0.08, 0.25);
                    merged(vec![
                        member(front_foot, front_top, lw * taper, lw, round),
                        member(back_foot, back_top, lw * taper, lw, round),
                        member(
                            along(front_top, front_foot, ry),
                            along(back_top, back_foot, ry),
                            lw * 0.6,
                            lw * 0.6,
                            round,
                        ),
                    ])
                };
                parts.add("leg_frame", frame);
            }
            add_back(rng, &mut parts);
            if rng.random_bool(0.6) {
                let y = u(rng, 0.08, 0.2);
                parts.add(
                    "stretcher",
                    member([-x, y, 0.0], [x, y, 0.0], lw * 0.6, lw * 0.6, round),
                );
            }
        }
        // Leg frames across the width: the front legs and a front rail as one part, the back
        // legs as another (running on up into the back with a top rail, or with a low rail
        // and a separate back), aprons or side stretchers between them.
        4 => {
            let ry = u(rng, 0.06, 0.25);
            let rail = |sz: f64, y: f64| {
                let (a, b) = if sz > 0.0 { (2, 3) } else { (0, 1) };
                between(&tops, &feet, a, b, y, lw * 0.7, round)
            };
            parts.add(
                "leg_frame",
                merged(vec![
                    member(feet[2], tops[2], lw * taper, lw, round),
                    member(feet[3], tops[3], lw * taper, lw, round),
                    rail(1.0, if rng.random_bool(0.5) { ry } else { top_y - lw }),
                ]),
            );
            let tall = rng.random_bool(0.5);
            if tall {
                let lean = back_angle.to_radians();
                let mut pieces = Vec::new();
                let top_of = |sx: f64| {
                    [
                        sx * x,
                        top_y + back_h * lean.cos(),
                        -z - back_h * lean.sin(),
                    ]
                };
                for (k, sx) in [(0usize, -1.0), (1, 1.0)] {
                    pieces.push(member(feet[k], tops[k], lw * taper, lw, round));
                    pieces.push(member(tops[k], top_of(sx), lw, lw * 0.9, round));
                }
                let (l, r) = (top_of(-1.0), top_of(1.0));
                let rh = u(rng, 0.02, 0.05);
                pieces.push(member(
                    [l[0], l[1] - rh, l[2]],
                    [r[0], r[1] - rh, r[2]],
                    rh,
                    rh,
                    false,
                ));
                parts.add("back_frame", merged(pieces));
            } else {
                parts.add(
                    "leg_frame",
                    merged(vec![
                        member(feet[0], tops[0], lw * taper, lw, round),
                        member(feet[1], tops[1], lw * taper, lw, round),
                        rail(-1.0, ry),
                    ]),
                );
                add_back(rng, &mut parts);
            }
            if rng.random_bool(0.5) {
                let y = if rng.random_bool(0.5) { ry } else { top_y - lw };
                for (a, b) in [(0usize, 2usize), (1, 3)] {
                    parts.add("side_rail", between(&tops, &feet, a, b, y, lw * 0.6, round));
                }
            }
        }
        // Side panels from the floor, the seat between them.
        3 => {
            let pt = u(rng, 0.01, 0.025);
            let ph = h + if rng.random_bool(0.5) {
                u(rng, 0.1, 0.25)
            } else {
                0.0
            };
            for sx in [-1.0, 1.0] {
                parts.add(
                    "side_panel",
                    board(
                        [pt, ph / 2.0, d / 2.0 * u(rng, 0.85, 1.0)],
                        [sx * (w / 2.0 + pt), ph / 2.0, 0.0],
                        UnitQuaternion::identity(),
                    ),
                );
            }
            add_back(rng, &mut parts);
            if rng.random_bool(0.6) {
                let rh = u(rng, 0.04, 0.1);
                parts.add(
                    "front_rail",
                    board(
                        [w / 2.0, rh / 2.0, 0.01],
                        [0.0, under - rh / 2.0 + EMBED, d / 2.0 - 0.02],
                        UnitQuaternion::identity(),
                    ),
                );
            }
        }
        // Stools: three or four splayed legs, no back.
        _ => {
            let n = if rng.random_bool(0.35) { 3 } else { 4 };
            let r_top = x.min(z).max(0.08);
            let r_foot = r_top + splay.max(u(rng, 0.02, 0.08));
            let start = u(rng, 0.0, std::f64::consts::TAU);
            let mut tops = Vec::new();
            let mut feet = Vec::new();
            for k in 0..n {
                let a = start + std::f64::consts::TAU * k as f64 / n as f64;
                tops.push([r_top * a.cos(), top_y, r_top * a.sin()]);
                feet.push([r_foot * a.cos(), 0.0, r_foot * a.sin()]);
            }
            for (tp, ft) in tops.iter().zip(&feet) {
                parts.add("leg", member(*ft, *tp, lw * taper, lw, round));
            }
            if rng.random_bool(0.6) {
                let y = u(rng, 0.1, 0.25);
                for k in 0..n {
                    let (a, b) = (
                        along(tops[k], feet[k], y),
                        along(tops[(k + 1) % n], feet[(k + 1) % n], y),
                    );
                    parts.add("stretcher", member(a, b, lw * 0.6, lw * 0.6, round));
                }
            }
        }
    }
    parts.finish("chair", rng, max_parts)
}

/// A reclined back from `base_y` at `z0`: one panel (flat or made of a few boards) or two
/// posts with rails or slats between them.
#[allow(clippy::too_many_arguments)]
fn back(
    rng: &mut impl Rng,
    parts: &mut Parts,
    w: f64,
    z0: f64,
    base_y: f64,
    bh: f64,
    angle: f64,
    lw: f64,
) {
    let bt = u(rng, 0.012, 0.035);
    let pivot = [0.0, base_y, z0];
    let lean = angle.to_radians();
    // The centre of a board of height `hh` starting `from` above the pivot, up the back.
    let up = |from: f64, hh: f64| {
        let m = from + hh / 2.0;
        [
            pivot[0],
            pivot[1] + m * lean.cos(),
            pivot[2] - m * lean.sin(),
        ]
    };
    let bw = w / 2.0 * u(rng, 0.8, 1.0);
    if rng.random_bool(0.5) {
        let gap = u(rng, 0.0, 0.02);
        parts.add(
            "back",
            board(
                [bw, (bh - gap) / 2.0, bt / 2.0],
                up(gap, bh - gap),
                recline(angle),
            ),
        );
        return;
    }
    let xp = bw - lw;
    for sx in [-1.0, 1.0] {
        let c = up(0.0, bh);
        parts.add(
            "back_post",
            board(
                [lw, bh / 2.0, bt / 2.0],
                [sx * xp, c[1], c[2]],
                recline(angle),
            ),
        );
    }
    let rh = u(rng, 0.03, 0.08);
    parts.add(
        "back_rail",
        board(
            [xp, rh / 2.0, bt / 2.0 * 0.8],
            up(bh - rh, rh),
            recline(angle),
        ),
    );
    if rng.random_bool(0.5) {
        let n = rng.random_range(2..=4usize);
        let sw = u(rng, 0.008, 0.02);
        for k in 0..n {
            let x = -xp + 2.0 * xp * (k + 1) as f64 / (n + 1) as f64;
            let c = up(0.02, bh - rh - 0.02);
            parts.add(
                "back_slat",
                board(
                    [sw, (bh - rh - 0.02) / 2.0, bt / 2.0 * 0.6],
                    [x, c[1], c[2]],
                    recline(angle),
                ),
            );
        }
    } else {
        let n = rng.random_range(1..=2usize);
        for k in 0..n {
            let f = (k + 1) as f64 / (n + 1) as f64;
            parts.add(
                "back_rail",
                board(
                    [xp, rh / 3.0, bt / 2.0 * 0.7],
                    up(f * (bh - rh), rh / 1.5),
                    recline(angle),
                ),
            );
        }
    }
}

/// Aprons under the seat between the leg tops, and stretchers between the legs lower down.
fn aprons_and_stretchers(
    rng: &mut impl Rng,
    parts: &mut Parts,
    tops: &[[f64; 3]],
    feet: &[[f64; 3]],
    under: f64,
    lw: f64,
) {
    let pairs = match rng.random_range(0..3u32) {
        0 => vec![],
        1 => vec![(0, 2), (1, 3)],
        _ => vec![(0, 2), (1, 3), (0, 1), (2, 3)],
    };
    let ah = u(rng, 0.03, 0.08);
    for &(a, b) in &pairs {
        let y = under - ah / 2.0 + EMBED;
        parts.add("apron", between(tops, feet, a, b, y, lw * 0.5, false));
    }
    let sy = u(rng, 0.08, 0.22);
    let stretchers = match rng.random_range(0..4u32) {
        0 | 1 => vec![],
        2 => vec![(0, 2), (1, 3)],
        _ => vec![(0, 2), (1, 3), (2, 3)],
    };
    for &(a, b) in &stretchers {
        parts.add(
            "stretcher",
            between(tops, feet, a, b, sy, lw * 0.55, rng.random_bool(0.5)),
        );
    }
}

/// An arm each side: a rest from the back to the front and a support, angled or upright.
fn arms(rng: &mut impl Rng, parts: &mut Parts, x: f64, d: f64, h: f64, lw: f64) {
    let ah = h + u(rng, 0.17, 0.25);
    let lean = u(rng, 0.0, 0.06);
    let round = rng.random_bool(0.5);
    for sx in [-1.0, 1.0] {
        let xx = sx * (x + lw);
        let (zb, zf) = (-d / 2.0, d / 2.0 - u(rng, 0.0, 0.06));
        parts.add(
            "arm_rest",
            member(
                [xx, ah, zb],
                [xx, ah - u(rng, 0.0, 0.03), zf + lw],
                lw,
                lw,
                round,
            ),
        );
        parts.add(
            "arm_support",
            member(
                [xx, h - EMBED, zf - lean],
                [xx, ah, zf],
                lw * 0.8,
                lw * 0.8,
                round,
            ),
        );
    }
}
