//! Slots: a loose part that matches a part already in the assembly, and where the assembly's
//! symmetry leaves a free place for it. [`Assembly::place`] puts a picked part there instead
//! of at the pose the network regressed (`--place slots`); [`Assembly::status`] tells whether
//! the assembly has room for a candidate at all, which `--select slots` ranks by.
//!
//! Furniture repeats parts about its mid-planes: four legs at the corners of a table, two side
//! panels of a bookcase, a top and a bottom board, a left and a right chair frame. The places
//! a picked part can take are the images of a given part it matches under the symmetries of
//! the given parts' bounding box: the mirror images about its three mid-planes, where the
//! picked part must match the given part's mirror image, and the half turn about its vertical
//! axis (`+Y`, the prepared frame's up), where it must match the given part itself. "Match" is
//! the rule of [`geometric_classes`](crate::relations::geometric_classes) (geometry alone: canonical
//! extents within 10 %, scaled canonical Chamfer under 0.02), with the improper sign flips of
//! the canonical axes for a mirror image. An image that lands on a given part of the same
//! extents (or on a part placed before it) is taken; of the free ones, the one whose centre is
//! nearest the network's predicted centre is the part's slot, and the part's pose is the given
//! part's pose carried over exactly. With no matching given part, or no free image, the
//! network's pose stays.
//!
//! Why: on real furniture the network's translation is its weakest output (a median miss of a
//! fifth of the item's diagonal on real tables) while the assembly itself says where a fourth
//! leg goes. Measured (docs/log/2026-12-21-real-furniture.md, sections 13–14), real IKEA
//! furniture from a box of parts, three seeds, 345 samples: placement alone PA 11.1 → 46.8 %;
//! with the selection too, MA 70.4 → 83.9 % and PA 56.7 %.
//!
//! The pose of a slot, for a given part at `(R_s, t_s)` and the box centre `c`: a mirror `M`
//! (one axis negated) gives `R = M R_s F`, `t = M (t_s − c) + c`, where `F` is the improper sign
//! flip of the picked part's canonical axes that maps its cloud closest onto the given part's
//! (`M` and `F` both improper, `R` is a rotation, and the picked part drawn at `R` is the
//! mirror image of the given part); the half turn `H = diag(−1, 1, −1)` gives `R = H R_s G`
//! with `G` the best proper flip.

use nalgebra::{Matrix3, Vector3};

use crate::canonical::{centroid, extents};
use crate::chamfer::chamfer_indexed;
use crate::geometry::{Point, Pose, bbox, to_point, to_vec};
use crate::nn::NearestIndex;
use crate::relations::{
    DEFAULT_EQUIVALENCE_CHAMFER, DEFAULT_EQUIVALENCE_TOLERANCE, IMPROPER_FLIPS, PROPER_FLIPS,
    canonical_chamfer_flipped, equivalence_bound, same_geometry,
};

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

/// What the given parts say of a loose part ([`Assembly::status`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SlotStatus {
    /// It matches no given part.
    Unmatched,
    /// It matches a given part and one of that part's images is free: the assembly has room
    /// for it.
    Free,
    /// It matches a given part and every image is taken: a spare.
    Full,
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

/// The given parts with their posed clouds (indexed), canonical extents and centroids, built
/// once per assembly and reused for every part placed in it.
pub struct Assembly<'a> {
    given: Vec<GivenPart<'a>>,
    /// Each given part's posed cloud, indexed (`points()` is the cloud).
    posed: Vec<NearestIndex>,
    extents: Vec<[f32; 3]>,
    centroids: Vec<Vector3<f64>>,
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
            extents: given.iter().map(|g| extents(g.canonical)).collect(),
            centroids: posed.iter().map(|p| to_vec(&centroid(p))).collect(),
            posed: posed.iter().map(|p| NearestIndex::new(p)).collect(),
            given: given.to_vec(),
            centre,
            taken_bound: TAKEN_CHAMFER * diagonal2,
        }
    }

    /// The free slots for a part with canonical cloud `part`: the images of every given part
    /// it matches (see the module docs) that land neither on a given part of its extents nor
    /// on a cloud of `placed` (parts placed before it). Empty when it matches no given part.
    pub fn free_slots(&self, part: &[Point], placed: &[Vec<Point>]) -> Vec<Slot> {
        self.slots(part, placed, false).1
    }

    /// Whether a part with canonical cloud `part` matches a given part, and if so whether one
    /// of the images is free ([`SlotStatus`]).
    pub fn status(&self, part: &[Point]) -> SlotStatus {
        match self.slots(part, &[], true) {
            (false, _) => SlotStatus::Unmatched,
            (true, free) if free.is_empty() => SlotStatus::Full,
            (true, _) => SlotStatus::Free,
        }
    }

    /// Whether `part` matches a given part (under a motion that has an image), and the free
    /// slots (only the first one found with `first_only`, which is all [`status`] needs; each
    /// flip parity is fitted only when a motion asks for it).
    ///
    /// [`status`]: Self::status
    fn slots(&self, part: &[Point], placed: &[Vec<Point>], first_only: bool) -> (bool, Vec<Slot>) {
        let size = extents(part);
        let alike: Vec<usize> = (0..self.given.len())
            .filter(|&i| same_geometry(&size, &self.extents[i], DEFAULT_EQUIVALENCE_TOLERANCE))
            .collect();
        let reach = size.into_iter().fold(0.0f32, f32::max) as f64;
        let placed_index: Vec<NearestIndex> = placed.iter().map(|p| NearestIndex::new(p)).collect();
        let (mut matched, mut slots) = (false, Vec::new());
        for &s in &alike {
            let source = &self.given[s];
            let bound = equivalence_bound(
                part.len(),
                source.canonical.len(),
                DEFAULT_EQUIVALENCE_CHAMFER,
            );
            // The flips of `part` that match the given part (proper) or its mirror image.
            let fit = |flips: &[[f32; 3]; 4]| -> Option<Matrix3<f64>> {
                let d = canonical_chamfer_flipped(source.canonical, part, flips);
                let best = (0..4).min_by(|&a, &b| d[a].total_cmp(&d[b]))?;
                (d[best] <= bound)
                    .then(|| Matrix3::from_diagonal(&Vector3::from(flips[best].map(f64::from))))
            };
            // Each parity's fit is computed when a motion first needs it.
            let (mut proper, mut improper) = (None, None);
            for motion in Motion::ALL {
                let flip = match motion {
                    Motion::HalfTurn => *proper.get_or_insert_with(|| fit(&PROPER_FLIPS)),
                    Motion::Mirror(_) => *improper.get_or_insert_with(|| fit(&IMPROPER_FLIPS)),
                };
                let Some(flip) = flip else { continue };
                matched = true;
                let m = motion.matrix();
                let image: Vec<Point> = self.posed[s]
                    .points()
                    .iter()
                    .map(|p| to_point(m * (to_vec(p) - self.centre) + self.centre))
                    .collect();
                let image_index = NearestIndex::new(&image);
                let centre = to_vec(&centroid(&image));
                let lands_on = |cloud_centroid: Vector3<f64>, index: &NearestIndex| {
                    // Clouds farther apart than the part is long cannot overlap.
                    (cloud_centroid - centre).norm() <= reach
                        && chamfer_indexed(&image, &image_index, index.points(), index)
                            <= self.taken_bound
                };
                let taken = alike
                    .iter()
                    .any(|&t| lands_on(self.centroids[t], &self.posed[t]))
                    || placed_index
                        .iter()
                        .any(|i| lands_on(to_vec(&centroid(i.points())), i));
                if taken {
                    continue;
                }
                let r = m * source.pose.rotation() * flip;
                let t = m * (to_vec(&source.pose.t) - self.centre) + self.centre;
                slots.push(Slot {
                    pose: Pose::from_rotation(&r, t),
                    source: s,
                    motion,
                });
                if first_only {
                    return (true, slots);
                }
            }
        }
        (matched, slots)
    }

    /// The free slot (of [`free_slots`](Self::free_slots)) whose centre is nearest the centre
    /// of `part` at the `predicted` pose, or `None` when there is none.
    pub fn place(&self, part: &[Point], predicted: &Pose, placed: &[Vec<Point>]) -> Option<Slot> {
        let want = to_vec(&centroid(&predicted.apply(part)));
        let distance = |s: &Slot| (to_vec(&centroid(&s.pose.apply(part))) - want).norm();
        // The first of equally near slots (`min_by` keeps the first minimum).
        self.free_slots(part, placed)
            .into_iter()
            .map(|s| (distance(&s), s))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, s)| s)
    }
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
        // All four legs given: every image of a leg is taken, so a fifth leg is a spare.
        assert!(asm.free_slots(&leg, &[]).is_empty());
        assert_eq!(asm.status(&leg), SlotStatus::Full);
        assert_eq!(asm.status(&top), SlotStatus::Unmatched);
        let three = Assembly::new(&given[..3]);
        assert_eq!(three.status(&leg), SlotStatus::Free);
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

    /// A bar with a knob off every mid-plane: no mirror symmetry of its own (chiral).
    fn chiral(n: usize) -> Vec<Point> {
        let mut pts = slab([0.4, 0.08, 0.05], n);
        pts.extend(
            slab([0.04, 0.04, 0.04], 5)
                .into_iter()
                .map(|p| [p[0] + 0.15, p[1] + 0.05, p[2] + 0.03]),
        );
        let c = centroid(&pts);
        pts.iter()
            .map(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]])
            .collect()
    }

    /// A chiral part on the left and a small block on the right (so the box is centred near
    /// x = 0); returns the given parts' posed clouds too.
    fn left_and_block<'a>(bar: &'a [Point], block: &'a [Point]) -> Vec<GivenPart<'a>> {
        vec![
            GivenPart {
                canonical: bar,
                pose: pose([-0.3, 0.0, 0.1], [0.2, 1.0, 0.3], 0.9),
            },
            GivenPart {
                canonical: block,
                pose: pose([0.3, 0.0, 0.1], [0.0, 1.0, 0.0], 0.0),
            },
        ]
    }

    /// The given parts' box centre.
    fn centre_of(given: &[GivenPart]) -> Vector3<f64> {
        let all: Vec<Point> = given
            .iter()
            .flat_map(|g| g.pose.apply(g.canonical))
            .collect();
        let (lo, hi) = bbox(&all);
        (to_vec(&lo) + to_vec(&hi)) / 2.0
    }

    #[test]
    fn a_mirror_image_twin_takes_the_mirror_slot_and_is_drawn_as_the_mirror_image() {
        // A left member and, picked, its mirror image (a right member): its canonical cloud is
        // the left one's with one axis negated.
        let bar = chiral(9);
        let right: Vec<Point> = bar.iter().map(|p| [p[0], p[1], -p[2]]).collect();
        let block = slab([0.02, 0.02, 0.02], 3);
        let given = left_and_block(&bar, &block);
        let asm = Assembly::new(&given);
        let slots = asm.free_slots(&right, &[]);
        // Only mirror images: the half turn would need the part itself, not its mirror image.
        assert!(!slots.is_empty());
        assert!(
            slots.iter().all(|s| s.motion != Motion::HalfTurn),
            "{slots:?}"
        );
        let slot = asm
            .place(&right, &pose([0.3, 0.0, 0.1], [1.0, 0.0, 0.0], 0.0), &[])
            .unwrap();
        assert_eq!(slot.motion, Motion::Mirror(0));
        assert!((slot.pose.rotation().determinant() - 1.0).abs() < 1e-6);
        let c = centre_of(&given);
        let mirrored: Vec<Point> = given[0]
            .pose
            .apply(&bar)
            .iter()
            .map(|p| [(2.0 * c.x) as f32 - p[0], p[1], p[2]])
            .collect();
        let d = chamfer_dense(&slot.pose.apply(&right), &mirrored);
        assert!(d < 1e-9, "mirror image off by {d}");
    }

    #[test]
    fn a_chiral_copy_takes_only_the_half_turn() {
        // A second copy of the same chiral member cannot be drawn as a mirror image; the half
        // turn carries it over exactly.
        let bar = chiral(9);
        let block = slab([0.02, 0.02, 0.02], 3);
        let given = left_and_block(&bar, &block);
        let slots = Assembly::new(&given).free_slots(&bar, &[]);
        assert_eq!(
            slots.iter().map(|s| s.motion).collect::<Vec<_>>(),
            vec![Motion::HalfTurn]
        );
        let c = centre_of(&given);
        let turned: Vec<Point> = given[0]
            .pose
            .apply(&bar)
            .iter()
            .map(|p| [(2.0 * c.x) as f32 - p[0], p[1], (2.0 * c.z) as f32 - p[2]])
            .collect();
        let d = chamfer_dense(&slots[0].pose.apply(&bar), &turned);
        assert!(d < 1e-9, "half turn off by {d}");
    }
}
