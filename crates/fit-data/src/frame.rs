//! The frame a sample is shown to the model in.
//!
//! Preparation normalises a shape by the bounding box of the **complete** shape (PartNet's
//! convention), so training and evaluation see the given parts in a frame that already knows
//! how far the missing parts reach. A user's assembly (`fit-complete`) can only be normalised
//! by its **given** parts. [`Frame::Given`] re-normalises a sample the way a user's would be:
//! the bounding box of its given parts (at their poses) is centred at the origin with a unit
//! diagonal, and every cloud of the sample — given parts, candidates of any shape — is
//! scaled with it (a user's loose parts are in the same units as the assembly).

use serde::{Deserialize, Serialize};

use crate::canonical::Normalisation;
use crate::geometry::Pose;
use crate::prepared::PreparedShape;
use crate::toolkit::Sample;

/// Which frame samples are shown in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// The prepared frame: the complete shape's bounding box (the paper's).
    #[default]
    Shape,
    /// The given parts' bounding box, as `fit-complete` normalises a user's assembly.
    Given,
}

/// The normalisation of sample `sample`'s given parts, in its shape's frame.
pub fn given_normalisation(shapes: &[PreparedShape], sample: &Sample) -> Normalisation {
    let shape = &shapes[sample.shape];
    let points: Vec<crate::Point> = sample
        .given(shape.num_parts())
        .into_iter()
        .flat_map(|p| shape.posed_part(p))
        .collect();
    Normalisation::of_points(&points)
}

impl PreparedShape {
    /// This shape in the frame `n` defines (`x' = (x − centre) / scale`): clouds scaled,
    /// poses moved and scaled, contacts scaled, the symmetry plane moved, and the recorded
    /// normalisation composed, so the shape's geometry is the same up to that similarity.
    pub fn renormalised(&self, n: &Normalisation) -> PreparedShape {
        let s = n.scale;
        let scale = |p: &crate::Point| [p[0] / s, p[1] / s, p[2] / s];
        let [nx, ny, nz, d] = self.sym_plane;
        let c = n.centre;
        let [c0x, c0y, c0z, s0] = self.normalisation;
        PreparedShape {
            id: self.id.clone(),
            part_pcs: self
                .part_pcs
                .iter()
                .map(|pts| pts.iter().map(scale).collect())
                .collect(),
            part_poses: self
                .part_poses
                .iter()
                .map(|p| Pose {
                    t: n.apply(&p.t),
                    q: p.q,
                })
                .collect(),
            part_ids: self.part_ids.clone(),
            geo_part_ids: self.geo_part_ids.clone(),
            contact_points: self
                .contact_points
                .chunks_exact(4)
                .flat_map(|e| [e[0], e[1] / s, e[2] / s, e[3] / s])
                .collect(),
            // n·x + d = 0 with x = s·x' + c: n·x' + (n·c + d) / s = 0.
            sym_plane: [nx, ny, nz, (nx * c[0] + ny * c[1] + nz * c[2] + d) / s],
            normalisation: [c0x + s0 * c[0], c0y + s0 * c[1], c0z + s0 * c[2], s0 * s],
        }
    }
}

/// Samples as the model sees them in `frame`: for [`Frame::Shape`] the inputs as they are;
/// for [`Frame::Given`] one re-normalised copy of every shape each sample uses, and the
/// samples pointing at those copies, with each sample's normalisation (to map predicted poses
/// back with [`pose_to_shape_frame`]).
pub fn in_frame(
    shapes: &[PreparedShape],
    samples: &[Sample],
    frame: Frame,
) -> (Vec<PreparedShape>, Vec<Sample>, Vec<Normalisation>) {
    let identity = Normalisation {
        centre: [0.0; 3],
        scale: 1.0,
    };
    if frame == Frame::Shape {
        return (
            shapes.to_vec(),
            samples.to_vec(),
            vec![identity; samples.len()],
        );
    }
    let norms: Vec<Normalisation> = samples
        .iter()
        .map(|s| given_normalisation(shapes, s))
        .collect();
    let (local, moved) =
        copies_per_sample(shapes, samples, |i, shape| shape.renormalised(&norms[i]));
    (local, moved, norms)
}

/// Each sample with its own copy of its shape and of each candidate's shape, made by
/// `make(sample index, shape)` (one copy per shape a sample uses), and the samples pointing at
/// those copies.
pub fn copies_per_sample(
    shapes: &[PreparedShape],
    samples: &[Sample],
    make: impl Fn(usize, &PreparedShape) -> PreparedShape,
) -> (Vec<PreparedShape>, Vec<Sample>) {
    let mut local = Vec::new();
    let mut moved = Vec::with_capacity(samples.len());
    for (i, s) in samples.iter().enumerate() {
        let mut index = std::collections::HashMap::new();
        let mut copy = |shape: usize, local: &mut Vec<PreparedShape>| {
            *index.entry(shape).or_insert_with(|| {
                local.push(make(i, &shapes[shape]));
                local.len() - 1
            })
        };
        let own = copy(s.shape, &mut local);
        let toolkit = s
            .toolkit
            .iter()
            .map(|c| crate::toolkit::Candidate {
                shape: copy(c.shape, &mut local),
                ..*c
            })
            .collect();
        moved.push(Sample {
            shape: own,
            missing: s.missing.clone(),
            toolkit,
        });
    }
    (local, moved)
}

/// A pose predicted in the frame `n` defines, back in the shape's frame: the rotation is
/// unchanged, the translation is `scale · t' + centre` (a candidate's own cloud is in the
/// shape frame's units, so `R p + scale · t' + centre` is where the scaled prediction put it).
pub fn pose_to_shape_frame(pose: &Pose, n: &Normalisation) -> Pose {
    Pose {
        t: n.invert(&pose.t),
        q: pose.q,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toolkit::Candidate;

    fn shape() -> PreparedShape {
        PreparedShape {
            id: "a".into(),
            part_pcs: vec![vec![[0.1, 0.0, 0.0], [-0.1, 0.0, 0.0]]; 3],
            part_poses: vec![
                Pose {
                    t: [0.2, 0.0, 0.0],
                    ..Pose::IDENTITY
                },
                Pose {
                    t: [-0.2, 0.0, 0.0],
                    ..Pose::IDENTITY
                },
                Pose {
                    t: [0.0, 0.3, 0.0],
                    ..Pose::IDENTITY
                },
            ],
            part_ids: vec![0, 0, 1],
            geo_part_ids: vec![0, 0, 1],
            contact_points: [1.0, 0.1, 0.0, 0.0].repeat(9),
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    #[test]
    fn given_frame_is_the_given_parts_unit_box_and_maps_back_exactly() {
        let shapes = vec![shape()];
        let sample = Sample {
            shape: 0,
            missing: vec![2],
            toolkit: vec![Candidate {
                shape: 0,
                part: 2,
                correct: true,
            }],
        };
        // Given parts 0 and 1 span x ∈ [−0.3, 0.3] at y = z = 0: centre 0, diagonal 0.6.
        let n = given_normalisation(&shapes, &sample);
        assert_eq!(n.centre, [0.0, 0.0, 0.0]);
        assert!((n.scale - 0.6).abs() < 1e-6);
        let (local, moved, norms) = in_frame(&shapes, std::slice::from_ref(&sample), Frame::Given);
        let s = &local[moved[0].shape];
        // The given parts now span a unit diagonal; the missing part moved with them.
        let given: Vec<crate::Point> = [0, 1].iter().flat_map(|&p| s.posed_part(p)).collect();
        let (lo, hi) = crate::geometry::bbox(&given);
        assert!(((hi[0] - lo[0]) - 1.0).abs() < 1e-6);
        assert!((s.part_poses[2].t[1] - 0.5).abs() < 1e-6);
        assert!((s.contact(0, 1)[1] - 0.1 / 0.6).abs() < 1e-6);
        // The true pose predicted in the new frame is the true pose back in the shape frame.
        let back = pose_to_shape_frame(&s.part_poses[2], &norms[0]);
        assert!((back.t[1] - 0.3).abs() < 1e-6, "{back:?}");
        // Shape frame: unchanged.
        let (same, _, ids) = in_frame(&shapes, &[sample], Frame::Shape);
        assert_eq!(same, shapes);
        assert_eq!(ids[0].scale, 1.0);
    }
}
