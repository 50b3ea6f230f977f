//! Slot placement: a picked part that is identical to a part already in the assembly is put
//! where the assembly's symmetry leaves a free place for such a part, instead of at the pose
//! the network regressed.
//!
//! Furniture repeats parts about its mid-planes: four legs at the corners of a table, two side
//! panels of a bookcase, a top and a bottom board. When the picked part is identical to a given
//! part (the rule of [`relations::identical`](crate::relations::identical), geometry alone),
//! the places it can take are that given part's images under the symmetries of the given parts'
//! bounding box: the mirror images about its three mid-planes and the half turn about its
//! vertical axis (`+Y`, the prepared frame's up). An image that lands on an identical given
//! part (or on a part placed before it) is taken; of the free ones, the one whose centre is
//! nearest the network's predicted centre is the part's slot, and the part's pose is the
//! given part's pose carried over exactly. With no identical given part, or no free image, the
//! network's pose stays.
//!
//! Why: on real furniture the network's translation is its weakest output (a median miss of a
//! fifth of the item's diagonal on real tables) while the assembly itself says where a fourth
//! leg goes. Measured (docs/log/2026-12-21-real-furniture.md, section 13): on real-dev's storage
//! pieces with a user's box of parts, PA 14.6 → 59.8 % (219 samples, seed 0); on the
//! procedural validation tables 76.5 → 84.8 %.
//!
//! The pose of a slot, for a given part at `(R_s, t_s)` and the box centre `c`: a mirror `M`
//! (one axis negated) gives `R = M R_s F`, `t = M (t_s − c) + c`, where `F` is the improper sign
//! flip of the picked part's canonical axes that maps its cloud closest onto the given part's
//! (furniture parts are mirror-symmetric in their own frame, so `F` makes `R` a rotation that
//! draws the mirror image); the half turn `H = diag(−1, 1, −1)` gives `R = H R_s G` with `G`
//! the best proper flip.

use nalgebra::{Matrix3, Vector3};

use crate::canonical::{centroid, extents};
use crate::chamfer::{chamfer_indexed, chamfer_small};
use crate::geometry::{Point, Pose, bbox, to_vec};
use crate::nn::NearestIndex;
use crate::relations::{DEFAULT_EQUIVALENCE_CHAMFER, DEFAULT_EQUIVALENCE_TOLERANCE, identical};

/// A slot is taken when an identical part's cloud is within this Chamfer distance of the image,
/// in units of the given parts' bounding-box diagonal squared: PA's threshold (`τ_p = 0.01`)
/// in a frame of unit diagonal.
pub const TAKEN_CHAMFER: f64 = 0.01;

/// How a slot is made from a given part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// The mirror image about the given parts' box mid-plane normal to this axis (0 = x,
    /// 1 = y (up), 2 = z).
    Mirror(usize),
    /// The half turn about the box's vertical axis.
    HalfTurn,
}

impl Motion {
    /// Every motion tried, in order (ties between equally near slots go to the first).
    pub const ALL: [Motion; 4] = [
        Motion::Mirror(0),
        Motion::Mirror(2),
        Motion::Mirror(1),
        Motion::HalfTurn,
    ];

    /// The linear part of the motion.
    fn matrix(self) -> Matrix3<f64> {
        let mut d = Vector3::new(1.0, 1.0, 1.0);
        match self {
            Motion::Mirror(a) => d[a] = -1.0,
            Motion::HalfTurn => {
                d[0] = -1.0;
                d[2] = -1.0;
            }
        }
        Matrix3::from_diagonal(&d)
    }

    /// A short name: `mirror x`, `mirror y`, `mirror z` or `half turn`.
    pub fn name(self) -> &'static str {
        match self {
            Motion::Mirror(0) => "mirror x",
            Motion::Mirror(1) => "mirror y",
            Motion::Mirror(_) => "mirror z",
            Motion::HalfTurn => "half turn",
        }
    }
}

/// A part already in the assembly: its canonical cloud and its pose.
#[derive(Debug, Clone, Copy)]
pub struct GivenPart<'a> {
    /// The canonical cloud.
    pub canonical: &'a [Point],
    /// Its pose in the assembly's frame.
    pub pose: Pose,
}

/// A free place for a picked part.
#[derive(Debug, Clone, PartialEq)]
pub struct Slot {
    /// The picked part's pose in the slot.
    pub pose: Pose,
    /// The given part (index into the given list) whose image the slot is.
    pub source: usize,
    /// The motion that maps the given part onto the slot.
    pub motion: Motion,
}

/// The given parts with their posed clouds and indexes, built once per assembly and reused
/// for every part placed in it.
pub struct Assembly<'a> {
    given: Vec<GivenPart<'a>>,
    posed: Vec<Vec<Point>>,
    index: Vec<NearestIndex>,
    centre: Vector3<f64>,
    taken_bound: f64,
}

impl<'a> Assembly<'a> {
    /// Indexes the given parts (at their poses).
    pub fn new(given: &[GivenPart<'a>]) -> Assembly<'a> {
        let posed: Vec<Vec<Point>> = given.iter().map(|g| g.pose.apply(g.canonical)).collect();
        let all: Vec<Point> = posed.iter().flatten().copied().collect();
        let (lo, hi) = if all.is_empty() {
            ([0.0; 3], [0.0; 3])
        } else {
            bbox(&all)
        };
        let centre = (to_vec(&lo) + to_vec(&hi)) / 2.0;
        let diagonal2 = (to_vec(&hi) - to_vec(&lo)).norm_squared();
        Assembly {
            index: posed.iter().map(|p| NearestIndex::new(p)).collect(),
            given: given.to_vec(),
            posed,
            centre,
            taken_bound: TAKEN_CHAMFER * diagonal2,
        }
    }

    /// The free slots for a part with canonical cloud `part`: the images of every given part
    /// identical to it that land neither on an identical given part nor on a cloud of `placed`
    /// (parts placed before it). Empty when no given part is identical to it.
    pub fn free_slots(&self, part: &[Point], placed: &[Vec<Point>]) -> Vec<Slot> {
        let twins: Vec<usize> = (0..self.given.len())
            .filter(|&i| {
                identical(
                    part,
                    self.given[i].canonical,
                    DEFAULT_EQUIVALENCE_TOLERANCE,
                    DEFAULT_EQUIVALENCE_CHAMFER,
                )
            })
            .collect();
        let reach = extents(part).into_iter().fold(0.0f32, f32::max) as f64;
        let placed_index: Vec<NearestIndex> = placed.iter().map(|p| NearestIndex::new(p)).collect();
        let mut slots = Vec::new();
        for &s in &twins {
            let source = &self.given[s];
            for motion in Motion::ALL {
                let m = motion.matrix();
                let image: Vec<Point> = self.posed[s]
                    .iter()
                    .map(|p| point(m * (to_vec(p) - self.centre) + self.centre))
                    .collect();
                let image_index = NearestIndex::new(&image);
                let centre = to_vec(&centroid(&image));
                let lands_on = |cloud: &[Point], index: &NearestIndex| {
                    // Clouds farther apart than the part is long cannot overlap.
                    (to_vec(&centroid(cloud)) - centre).norm() <= reach
                        && chamfer_indexed(&image, &image_index, cloud, index) <= self.taken_bound
                };
                let taken = twins
                    .iter()
                    .any(|&t| lands_on(&self.posed[t], &self.index[t]))
                    || placed
                        .iter()
                        .zip(&placed_index)
                        .any(|(c, i)| lands_on(c, i));
                if taken {
                    continue;
                }
                let flip = best_flip(part, source.canonical, motion == Motion::HalfTurn);
                let r = m * source.pose.rotation() * flip;
                let t = m * (to_vec(&source.pose.t) - self.centre) + self.centre;
                slots.push(Slot {
                    pose: Pose::from_rotation(&r, t),
                    source: s,
                    motion,
                });
            }
        }
        slots
    }

    /// The free slot (of [`free_slots`](Self::free_slots)) whose centre is nearest the centre
    /// of `part` at the `predicted` pose, or `None` when there is none.
    pub fn place(&self, part: &[Point], predicted: &Pose, placed: &[Vec<Point>]) -> Option<Slot> {
        let want = to_vec(&centroid(&predicted.apply(part)));
        let distance = |s: &Slot| (to_vec(&centroid(&s.pose.apply(part))) - want).norm();
        let slots = self.free_slots(part, placed);
        let mut best: Option<(f64, Slot)> = None;
        for s in slots {
            let d = distance(&s);
            if best.as_ref().is_none_or(|(b, _)| d < *b) {
                best = Some((d, s));
            }
        }
        best.map(|(_, s)| s)
    }
}

/// The sign flip of the canonical axes (proper when `proper`, else improper) that maps `part`
/// closest onto `onto` (Chamfer distance); ties go to the first in a fixed order.
fn best_flip(part: &[Point], onto: &[Point], proper: bool) -> Matrix3<f64> {
    let signs: [[f64; 3]; 4] = if proper {
        [
            [1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0],
            [-1.0, 1.0, -1.0],
            [-1.0, -1.0, 1.0],
        ]
    } else {
        [
            [-1.0, 1.0, 1.0],
            [1.0, -1.0, 1.0],
            [1.0, 1.0, -1.0],
            [-1.0, -1.0, -1.0],
        ]
    };
    let mut best = (f64::INFINITY, signs[0]);
    for s in signs {
        let flipped: Vec<Point> = part
            .iter()
            .map(|p| [p[0] * s[0] as f32, p[1] * s[1] as f32, p[2] * s[2] as f32])
            .collect();
        let d = chamfer_small(&flipped, onto);
        if d < best.0 {
            best = (d, s);
        }
    }
    Matrix3::from_diagonal(&Vector3::from(best.1))
}

fn point(v: Vector3<f64>) -> Point {
    crate::geometry::to_point(v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chamfer::chamfer_dense;

    /// A box-shaped cloud of extents `e`, centred: an `n × n` grid on each of its six faces
    /// (symmetric under every sign flip of the axes).
    fn slab(e: [f32; 3], n: usize) -> Vec<Point> {
        let g = |i: usize| i as f32 / (n - 1) as f32 - 0.5;
        let mut pts = Vec::new();
        for axis in 0..3 {
            let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
            for side in [-0.5f32, 0.5] {
                for i in 0..n {
                    for j in 0..n {
                        let mut p = [0.0f32; 3];
                        p[axis] = side * e[axis];
                        p[a] = g(i) * e[a];
                        p[b] = g(j) * e[b];
                        pts.push(p);
                    }
                }
            }
        }
        pts
    }

    /// An asymmetric part: a long bar with a knob near one end (mirror images differ from the
    /// part itself, so a wrong flip shows).
    fn knobbed(n: usize) -> Vec<Point> {
        let mut pts = slab([0.4, 0.06, 0.04], n);
        pts.extend(
            slab([0.05, 0.05, 0.05], 5)
                .into_iter()
                .map(|p| [p[0] + 0.15, p[1] + 0.05, p[2]]),
        );
        let c = centroid(&pts);
        pts.iter()
            .map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            .collect()
    }

    fn pose(t: [f32; 3], axis: [f64; 3], angle: f64) -> Pose {
        let r = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(Vector3::from(axis)),
            angle,
        );
        Pose::from_rotation(r.matrix(), to_vec(&t))
    }

    /// Four legs at the corners of a square, standing straight, under a top.
    fn table() -> (Vec<Point>, Vec<Point>, Vec<Pose>) {
        let leg = slab([0.5, 0.05, 0.05], 9);
        let top = slab([0.9, 0.7, 0.04], 9);
        // Canonical x (the leg's length) along the vertical.
        let upright =
            |x: f32, z: f32| pose([x, -0.25, z], [0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let poses = vec![
            upright(-0.4, -0.3),
            upright(0.4, -0.3),
            upright(0.4, 0.3),
            upright(-0.4, 0.3),
            pose(
                [0.0, 0.02, 0.0],
                [1.0, 0.0, 0.0],
                std::f64::consts::FRAC_PI_2,
            ),
        ];
        (leg, top, poses)
    }

    #[test]
    fn a_missing_leg_goes_to_the_free_corner_exactly() {
        let (leg, top, poses) = table();
        for missing in 0..4 {
            let given: Vec<GivenPart> = (0..5)
                .filter(|&i| i != missing)
                .map(|i| GivenPart {
                    canonical: if i < 4 { &leg } else { &top },
                    pose: poses[i],
                })
                .collect();
            let asm = Assembly::new(&given);
            let slots = asm.free_slots(&leg, &[]);
            // Every free slot is the missing corner (reached from several legs and motions).
            assert!(!slots.is_empty(), "corner {missing}: no slot");
            let truth = poses[missing].apply(&leg);
            for s in &slots {
                let d = chamfer_dense(&s.pose.apply(&leg), &truth);
                assert!(d < 1e-9, "corner {missing}: slot {:?} off by {d}", s.motion);
            }
            // Wherever the network put it, the leg lands in the corner.
            let wild = pose([0.1, 0.3, -0.2], [1.0, 1.0, 0.0], 0.7);
            let placed = asm.place(&leg, &wild, &[]).expect("a slot");
            assert!(chamfer_dense(&placed.pose.apply(&leg), &truth) < 1e-9);
        }
    }

    #[test]
    fn a_part_unlike_every_given_part_has_no_slot() {
        let (leg, top, poses) = table();
        let given: Vec<GivenPart> = (0..4)
            .map(|i| GivenPart {
                canonical: &leg,
                pose: poses[i],
            })
            .collect();
        let asm = Assembly::new(&given);
        assert!(asm.free_slots(&top, &[]).is_empty());
        assert_eq!(asm.place(&top, &poses[4], &[]), None);
        // All four legs given: every image of a leg is taken.
        assert!(asm.free_slots(&leg, &[]).is_empty());
    }

    #[test]
    fn two_missing_legs_take_the_two_free_corners_once_each() {
        let (leg, top, poses) = table();
        let given: Vec<GivenPart> = [0usize, 1, 4]
            .iter()
            .map(|&i| GivenPart {
                canonical: if i < 4 { &leg } else { &top },
                pose: poses[i],
            })
            .collect();
        let asm = Assembly::new(&given);
        let first = asm.place(&leg, &poses[2], &[]).expect("first slot");
        let a = first.pose.apply(&leg);
        assert!(chamfer_dense(&a, &poses[2].apply(&leg)) < 1e-9);
        // The corner the first leg took is not offered again, even predicted there.
        let second = asm.place(&leg, &poses[2], &[a]).expect("second slot");
        assert!(chamfer_dense(&second.pose.apply(&leg), &poses[3].apply(&leg)) < 1e-9);
    }

    #[test]
    fn an_asymmetric_part_is_drawn_as_the_mirror_image_of_its_twin() {
        // Two side members, the right one the mirror image of the left about x = 0; the picked
        // part is a second copy of the same canonical cloud. Its slot must draw the mirror
        // image: a proper rotation times the part's own best improper flip.
        let bar = knobbed(9);
        let left = pose([-0.3, 0.0, 0.1], [0.2, 1.0, 0.3], 0.9);
        let anchor = slab([0.02, 0.02, 0.02], 3);
        let given = [
            GivenPart {
                canonical: &bar,
                pose: left,
            },
            // A small part on the right, so the box is centred at x = 0.
            GivenPart {
                canonical: &anchor,
                pose: pose([0.3, 0.0, 0.1], [0.0, 1.0, 0.0], 0.0),
            },
        ];
        let asm = Assembly::new(&given);
        let slot = asm
            .place(&bar, &pose([0.3, 0.0, 0.1], [1.0, 0.0, 0.0], 0.0), &[])
            .unwrap();
        assert_eq!(slot.motion, Motion::Mirror(0));
        let r = slot.pose.rotation();
        assert!((r.determinant() - 1.0).abs() < 1e-6);
        let posed_left = left.apply(&bar);
        let (lo, hi) = bbox(&[posed_left.clone(), given[1].pose.apply(&anchor)].concat());
        let cx = (lo[0] + hi[0]) / 2.0;
        let mirrored: Vec<Point> = posed_left
            .iter()
            .map(|p| [2.0 * cx - p[0], p[1], p[2]])
            .collect();
        // The bar is mirror-symmetric across its canonical z = 0 (the knob is centred there),
        // so the flip diag(1, 1, −1) draws the mirror image exactly.
        let d = chamfer_dense(&slot.pose.apply(&bar), &mirrored);
        assert!(d < 1e-4, "mirror image off by {d}");
    }
}
