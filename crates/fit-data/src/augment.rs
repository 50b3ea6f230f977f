//! Training-time augmentation of whole assemblies: quarter turns about the up axis and
//! anisotropic stretches.
//!
//! Why: the generator builds every piece of furniture with its width along x and its depth
//! along z, its back (or doors) facing one way. Real furniture is not so aligned: of
//! `real-dev`'s 48 chairs, tables and storage pieces, 7 are deeper along x than along z, and one
//! chair's back is on +x (measured on the raw meshes, docs/log/2026-12-21-real-furniture.md
//! section 8). A quarter turn of a sample is another valid assembly, and so is a stretched one
//! (real proportions differ from the generator's ranges).
//!
//! A transform `M = S · Q` (`Q` a turn about +Y by a multiple of 90°, `S = diag(sx, sy, sz)`)
//! maps a shape's points `p` to `M p`. For a part posed by `(R, t)` the new pose is
//! `(Q R, M t)` and its canonical cloud becomes `(Q R)ᵀ M R c` (the cloud itself for a pure
//! turn), so `R' c' + t' = M (R c + t)` exactly: the targets stay consistent with the inputs.
//! Contact points (in each part's canonical frame) go the same way; the mirror plane's normal
//! becomes `M⁻ᵀ n`, renormalised.

use nalgebra::{Matrix3, Vector3};
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::DataError;
use crate::geometry::{Point, Pose};
use crate::prepared::PreparedShape;
use crate::toolkit::Sample;

/// `train.augment`: what is applied to each training sample (nothing by default).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Augment {
    /// Turn each sample about the up axis by a multiple of 90° drawn uniformly.
    pub quarter_turns: bool,
    /// Stretch each sample along x, y and z by independent factors drawn uniformly from
    /// `[1 − scale, 1 + scale]` (0: none; at most 0.9).
    pub scale: f64,
}

impl Augment {
    /// True when nothing is applied.
    pub fn is_off(&self) -> bool {
        !self.quarter_turns && self.scale == 0.0
    }

    /// Checks the ranges: `scale` must be in `[0, 0.9]`.
    pub fn validate(&self) -> crate::Result<()> {
        if !(0.0..=0.9).contains(&self.scale) {
            return Err(DataError::Invalid(format!(
                "scale must be in [0, 0.9], got {}",
                self.scale
            )));
        }
        Ok(())
    }

    /// One transform drawn from this augmentation.
    pub fn draw(&self, rng: &mut impl Rng) -> Transform {
        let turns = if self.quarter_turns {
            rng.random_range(0..4u8)
        } else {
            0
        };
        let mut stretch = [1.0; 3];
        if self.scale > 0.0 {
            for s in &mut stretch {
                *s = rng.random_range(1.0 - self.scale..=1.0 + self.scale);
            }
        }
        Transform { turns, stretch }
    }
}

/// `M = diag(stretch) · Q(turns · 90°)`, see the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Quarter turns about +Y (0..4), counter-clockwise seen from above.
    pub turns: u8,
    /// Factors along x, y, z, applied after the turn.
    pub stretch: [f64; 3],
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        turns: 0,
        stretch: [1.0; 3],
    };

    /// The turn `Q` (exact: entries 0 and ±1).
    pub fn turn(&self) -> Matrix3<f64> {
        let (s, c) = match self.turns % 4 {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        };
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    }

    /// `M = S · Q`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.stretch)) * self.turn()
    }

    /// `shape` transformed by `M`: poses, canonical clouds, contacts and the mirror plane.
    pub fn apply(&self, shape: &PreparedShape) -> PreparedShape {
        let m = self.matrix();
        let q = self.turn();
        let stretched = self.stretch != [1.0; 3];
        let mut out = shape.clone();
        for (i, pose) in shape.part_poses.iter().enumerate() {
            let r = pose.rotation();
            let t = m * Vector3::new(pose.t[0] as f64, pose.t[1] as f64, pose.t[2] as f64);
            let r_new = q * r;
            out.part_poses[i] = Pose::from_rotation(&r_new, t);
            if stretched {
                // The cloud in the new part frame: (Q R)ᵀ M R c.
                let local = r_new.transpose() * m * r;
                let map = |p: &Point| {
                    let v = local * Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    [v.x as f32, v.y as f32, v.z as f32]
                };
                out.part_pcs[i] = shape.part_pcs[i].iter().map(map).collect();
                let n = shape.num_parts();
                for j in 0..n {
                    let o = (i * n + j) * 4;
                    let c = &shape.contact_points[o + 1..o + 4];
                    let [x, y, z] = map(&[c[0], c[1], c[2]]);
                    out.contact_points[o + 1..o + 4].copy_from_slice(&[x, y, z]);
                }
            }
        }
        // n·x + d = 0 with x = M⁻¹ x': (M⁻ᵀ n)·x' + d = 0, renormalised.
        let [nx, ny, nz, d] = shape.sym_plane.map(f64::from);
        let inv_t = m
            .try_inverse()
            .map(|inv| inv.transpose())
            .unwrap_or_else(Matrix3::identity);
        let n = inv_t * Vector3::new(nx, ny, nz);
        let len = n.norm().max(1e-12);
        out.sym_plane = [n.x / len, n.y / len, n.z / len, d / len].map(|v| v as f32);
        out
    }
}

/// The samples with `transforms[i]` applied to sample `i`: every sample gets its own copy of
/// its shape and of each candidate's shape (one transform per sample, so a correct candidate's
/// pose target moves with the given parts), and the samples pointing at those copies.
///
/// # Panics
/// When `transforms` and `samples` differ in length (a caller's bug).
pub fn apply_to_samples(
    shapes: &[PreparedShape],
    samples: &[Sample],
    transforms: &[Transform],
) -> (Vec<PreparedShape>, Vec<Sample>) {
    assert_eq!(samples.len(), transforms.len(), "one transform per sample");
    crate::frame::copies_per_sample(shapes, samples, |i, shape| transforms[i].apply(shape))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::toolkit::Candidate;
    use rand::SeedableRng;

    fn shape() -> PreparedShape {
        let tilted = Pose::from_rotation(
            &nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 0.7).into_inner(),
            Vector3::new(0.1, -0.2, 0.3),
        );
        PreparedShape {
            id: "a".into(),
            part_pcs: vec![
                vec![[0.1, 0.0, 0.0], [-0.1, 0.02, 0.0], [0.0, 0.0, 0.05]],
                vec![[0.2, 0.1, -0.1], [0.0, -0.1, 0.0], [0.03, 0.0, 0.3]],
            ],
            part_poses: vec![
                Pose {
                    t: [0.2, 0.1, -0.3],
                    ..Pose::IDENTITY
                },
                tilted,
            ],
            part_ids: vec![0, 1],
            geo_part_ids: vec![0, 1],
            contact_points: vec![
                0.0, 0.0, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 1.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0,
            ],
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn a_quarter_turn_takes_x_to_minus_z_and_keeps_the_clouds() {
        let tf = Transform {
            turns: 1,
            stretch: [1.0; 3],
        };
        // Counter-clockwise seen from above (+Y): x → −z, z → x.
        let q = tf.turn();
        assert_eq!(q * Vector3::x(), -Vector3::z());
        assert_eq!(q * Vector3::z(), Vector3::x());
        let s = shape();
        let out = tf.apply(&s);
        assert_eq!(out.part_pcs, s.part_pcs);
        assert!(close(&out.part_poses[0].t, &[-0.3, 0.1, -0.2]));
        assert!(close(&out.sym_plane, &[0.0, 0.0, -1.0, 0.0]));
        assert_eq!(out.contact_points, s.contact_points);
    }

    #[test]
    fn posed_points_move_by_m_exactly() {
        let s = shape();
        let tf = Transform {
            turns: 3,
            stretch: [1.2, 0.8, 1.1],
        };
        let m = tf.matrix();
        let out = tf.apply(&s);
        for p in 0..s.num_parts() {
            let before = s.posed_part(p);
            let after = out.posed_part(p);
            for (b, a) in before.iter().zip(&after) {
                let want = m * Vector3::new(b[0] as f64, b[1] as f64, b[2] as f64);
                assert!(close(a, &[want.x as f32, want.y as f32, want.z as f32]));
            }
        }
        // A point on the mirror plane stays on it: x = 0 stretched is still x' = 0 after a
        // turn by 270° it is z' = 0.
        assert!(close(&out.sym_plane, &[0.0, 0.0, 1.0, 0.0]));
    }

    #[test]
    fn samples_get_their_own_transformed_copies() {
        let shapes = vec![shape(), shape()];
        let sample = |shape| Sample {
            shape,
            missing: vec![1],
            toolkit: vec![
                Candidate {
                    shape,
                    part: 1,
                    correct: true,
                },
                Candidate {
                    shape: 1 - shape,
                    part: 0,
                    correct: false,
                },
            ],
        };
        let samples = vec![sample(0), sample(1)];
        let tfs = [
            Transform::IDENTITY,
            Transform {
                turns: 2,
                stretch: [1.0; 3],
            },
        ];
        let (local, moved) = apply_to_samples(&shapes, &samples, &tfs);
        assert_eq!(local.len(), 4);
        assert_eq!(moved[0].toolkit[0].shape, moved[0].shape);
        assert_eq!(local[moved[0].shape], shapes[0]);
        let turned = &local[moved[1].shape];
        assert!(close(&turned.part_poses[0].t, &[-0.2, 0.1, 0.3]));
    }

    #[test]
    fn draws_stay_in_range_and_off_draws_the_identity() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        assert_eq!(Augment::default().draw(&mut rng), Transform::IDENTITY);
        let a = Augment {
            quarter_turns: true,
            scale: 0.2,
        };
        let mut seen = [false; 4];
        for _ in 0..200 {
            let t = a.draw(&mut rng);
            seen[t.turns as usize] = true;
            assert!(t.stretch.iter().all(|s| (0.8..=1.2).contains(s)));
        }
        assert!(seen.iter().all(|&s| s));
        assert!(Augment { scale: 1.5, ..a }.validate().is_err());
    }
}
