//! Storage furniture of the second generator: bookcases and cabinets (sides, top, bottom,
//! back, shelves, plinth, doors, drawers), open shelving on two ladders, cube shelves, low TV
//! units on legs, and open boxes.

use nalgebra::UnitQuaternion;
use rand::{Rng, RngExt};

use super::{EMBED, Parts, board, member, merged, u};
use crate::synth::builder::Spec;

/// One random storage piece of at most `max_parts` parts.
pub fn storage(rng: &mut impl Rng, max_parts: usize) -> Spec {
    let id = UnitQuaternion::identity();
    let bt = u(rng, 0.012, 0.03);
    let mut parts = Parts::default();
    match rng.random_range(0..100u32) {
        // A carcase: bookcase, cabinet or chest.
        0..=49 => {
            let w = u(rng, 0.4, 1.2);
            let h = u(rng, 0.5, 2.0);
            let d = u(rng, 0.25, 0.6);
            carcase(rng, &mut parts, w, h, d, bt, 0.0);
            let inner = h - 2.0 * bt;
            let closed = rng.random_range(0..3u32);
            let shelves = rng.random_range(0..=((h / 0.35) as usize).min(5));
            for k in 0..shelves {
                let y = bt + inner * (k + 1) as f64 / (shelves + 1) as f64;
                parts.add("shelf", inner_shelf(w, d, bt, y));
            }
            match closed {
                // Doors over the front, one or two.
                1 => {
                    let n = if w > 0.6 { 2 } else { 1 };
                    let dw = w / (2 * n) as f64;
                    for k in 0..n {
                        let x = -w / 2.0 + dw * (2 * k + 1) as f64;
                        parts.add(
                            "door",
                            board(
                                [dw - 0.002, h / 2.0 - 0.004, 0.009],
                                [x, h / 2.0, d / 2.0 + 0.009 - EMBED],
                                id,
                            ),
                        );
                    }
                }
                // Drawers in the lower part: a front each.
                2 => {
                    let n = rng.random_range(1..=3usize);
                    let dh = (inner * 0.5 / n as f64).min(0.25);
                    for k in 0..n {
                        let y = bt + dh * (k as f64 + 0.5);
                        parts.add(
                            "drawer_front",
                            board(
                                [w / 2.0 - 0.003, dh / 2.0 - 0.003, 0.009],
                                [0.0, y, d / 2.0 + 0.009 - EMBED],
                                id,
                            ),
                        );
                    }
                }
                _ => {}
            }
        }
        // Open shelving on two ladders (two posts and rungs, one part each side).
        50..=64 => {
            let w = u(rng, 0.5, 1.0);
            let h = u(rng, 0.8, 2.0);
            let d = u(rng, 0.3, 0.5);
            let pw = u(rng, 0.015, 0.03);
            for sx in [-1.0, 1.0] {
                let x = sx * (w / 2.0 + pw);
                let mut pieces = vec![
                    member([x, 0.0, -d / 2.0], [x, h, -d / 2.0], pw, pw, false),
                    member([x, 0.0, d / 2.0], [x, h, d / 2.0], pw, pw, false),
                ];
                for y in [0.1, h / 2.0, h - 0.05] {
                    pieces.push(member(
                        [x, y, -d / 2.0],
                        [x, y, d / 2.0],
                        pw * 0.6,
                        pw * 0.6,
                        false,
                    ));
                }
                parts.add("ladder", merged(pieces));
            }
            let n = rng.random_range(2..=((h / 0.35) as usize).clamp(2, 6));
            for k in 0..n {
                let y = 0.12 + (h - 0.2) * k as f64 / (n - 1) as f64;
                parts.add(
                    "shelf",
                    board([w / 2.0 + EMBED, bt / 2.0, d / 2.0 - pw], [0.0, y, 0.0], id),
                );
            }
        }
        // Cube shelves: an outer box and a grid of dividers.
        65..=79 => {
            let (cols, rows) = (rng.random_range(1..=4usize), rng.random_range(1..=4usize));
            let cell = u(rng, 0.3, 0.4);
            let (w, h, d) = (
                cols as f64 * cell + 2.0 * bt,
                rows as f64 * cell + 2.0 * bt,
                u(rng, 0.3, 0.4),
            );
            carcase(rng, &mut parts, w, h, d, bt, 0.0);
            for c in 1..cols {
                let x = -w / 2.0 + bt + cell * c as f64;
                parts.add(
                    "divider",
                    board(
                        [bt / 2.0, h / 2.0 - bt, d / 2.0 - 0.01],
                        [x, h / 2.0, 0.005],
                        id,
                    ),
                );
            }
            for r in 1..rows {
                let y = bt + cell * r as f64;
                parts.add("shelf", inner_shelf(w, d, bt, y));
            }
        }
        // A low TV unit, sometimes on legs.
        80..=89 => {
            let w = u(rng, 0.9, 1.8);
            let h = u(rng, 0.3, 0.55);
            let d = u(rng, 0.3, 0.5);
            let legs = rng.random_bool(0.5);
            let lift = if legs { u(rng, 0.08, 0.2) } else { 0.0 };
            carcase(rng, &mut parts, w, h, d, bt, lift);
            if rng.random_bool(0.6) {
                parts.add(
                    "divider",
                    board(
                        [bt / 2.0, h / 2.0 - bt, d / 2.0 - 0.01],
                        [0.0, lift + h / 2.0, 0.005],
                        id,
                    ),
                );
            }
            if legs {
                let lw = u(rng, 0.015, 0.03);
                let splay = u(rng, 0.0, 0.04);
                for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
                    let (x, z) = (sx * (w / 2.0 - 0.05), sz * (d / 2.0 - 0.05));
                    parts.add(
                        "leg",
                        member(
                            [x + sx * splay, 0.0, z + sz * splay],
                            [x, lift + EMBED, z],
                            lw * 0.7,
                            lw,
                            rng.random_bool(0.5),
                        ),
                    );
                }
            }
        }
        // An open box: a bottom and four walls.
        _ => {
            let (w, h, d) = (u(rng, 0.25, 0.6), u(rng, 0.12, 0.35), u(rng, 0.2, 0.45));
            parts.add(
                "bottom",
                board(
                    [w / 2.0 - bt, bt / 2.0, d / 2.0 - bt],
                    [0.0, bt / 2.0, 0.0],
                    id,
                ),
            );
            for sz in [-1.0, 1.0] {
                parts.add(
                    "front_back",
                    board(
                        [w / 2.0, h / 2.0, bt / 2.0],
                        [0.0, h / 2.0, sz * (d / 2.0 - bt / 2.0)],
                        id,
                    ),
                );
            }
            for sx in [-1.0, 1.0] {
                parts.add(
                    "side",
                    board(
                        [bt / 2.0, h / 2.0, d / 2.0 - bt],
                        [sx * (w / 2.0 - bt / 2.0), h / 2.0, 0.0],
                        id,
                    ),
                );
            }
        }
    }
    parts.finish("storage", rng, max_parts)
}

/// A shelf between a carcase's sides at height `y`, set back a little from the front.
fn inner_shelf(w: f64, d: f64, bt: f64, y: f64) -> crate::mesh::TriMesh {
    board(
        [w / 2.0 - bt, bt / 2.0, d / 2.0 - 0.01],
        [0.0, y, 0.005],
        UnitQuaternion::identity(),
    )
}

/// The carcase of a box-shaped piece standing `lift` above the floor: two sides, a top and a
/// bottom between them, a thin back, and sometimes a plinth under the front.
fn carcase(rng: &mut impl Rng, parts: &mut Parts, w: f64, h: f64, d: f64, bt: f64, lift: f64) {
    let id = UnitQuaternion::identity();
    let top_over = rng.random_bool(0.4);
    let side_h = if top_over { h - bt } else { h };
    for sx in [-1.0, 1.0] {
        parts.add(
            "side",
            board(
                [bt / 2.0, side_h / 2.0, d / 2.0],
                [sx * (w / 2.0 - bt / 2.0), lift + side_h / 2.0, 0.0],
                id,
            ),
        );
    }
    let plinth = lift == 0.0 && rng.random_bool(0.4);
    let bottom_y = if plinth { u(rng, 0.05, 0.1) } else { bt / 2.0 };
    if top_over {
        parts.add(
            "top",
            board(
                [w / 2.0 + u(rng, 0.0, 0.02), bt / 2.0, d / 2.0 + 0.005],
                [0.0, lift + h - bt / 2.0, 0.0],
                id,
            ),
        );
    } else {
        parts.add(
            "top",
            board(
                [w / 2.0 - bt + EMBED, bt / 2.0, d / 2.0],
                [0.0, lift + h - bt / 2.0, 0.0],
                id,
            ),
        );
    }
    parts.add(
        "bottom",
        board(
            [w / 2.0 - bt + EMBED, bt / 2.0, d / 2.0],
            [0.0, lift + bottom_y, 0.0],
            id,
        ),
    );
    if rng.random_bool(0.75) {
        parts.add(
            "back",
            board(
                [w / 2.0 - 0.003, side_h / 2.0 - 0.003, 0.003],
                [0.0, lift + side_h / 2.0, -d / 2.0 + 0.003],
                id,
            ),
        );
    }
    if plinth {
        parts.add(
            "plinth",
            board(
                [w / 2.0 - bt + EMBED, bottom_y / 2.0, bt / 2.0],
                [0.0, bottom_y / 2.0, d / 2.0 - 0.02],
                id,
            ),
        );
    }
}
