//! Up-axis conventions. The training data's frame is PartNet's: **+Y up**; the procedural
//! generator also puts the front at +Z (a chair's backrest at −Z) and mirrors left and right
//! across x = 0. A user's meshes may come Z-up (Blender's default export, many CAD tools): an
//! [`UpAxis`] names the user's up axis and turns their coordinates into the training frame and
//! back, with an exact axis permutation (no rounding), so a Z-up assembly is seen exactly as
//! its Y-up copy would be.

use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::Point;
use crate::error::DataError;

/// Which axis of a user's frame points up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpAxis {
    /// +Y (the training data's convention).
    #[default]
    Y,
    /// −Y.
    NegY,
    /// +Z; the user's −Y (Blender's front) becomes the training frame's +Z (front).
    Z,
    /// −Z.
    NegZ,
    /// +X.
    X,
    /// −X.
    NegX,
}

impl UpAxis {
    /// Every axis, in the order of [`UpAxis::name`]'s list.
    pub const ALL: [UpAxis; 6] = [
        UpAxis::Y,
        UpAxis::NegY,
        UpAxis::Z,
        UpAxis::NegZ,
        UpAxis::X,
        UpAxis::NegX,
    ];

    /// The command-line name (`y`, `-y`, `z`, `-z`, `x`, `-x`).
    pub fn name(self) -> &'static str {
        match self {
            UpAxis::Y => "y",
            UpAxis::NegY => "-y",
            UpAxis::Z => "z",
            UpAxis::NegZ => "-z",
            UpAxis::X => "x",
            UpAxis::NegX => "-x",
        }
    }

    /// A user-frame point in the training frame (+Y up): a proper rotation by a right angle
    /// (or two) that takes this axis to +Y.
    pub fn to_training(self, p: &Point) -> Point {
        let [x, y, z] = *p;
        match self {
            UpAxis::Y => [x, y, z],
            UpAxis::NegY => [x, -y, -z],
            UpAxis::Z => [x, z, -y],
            UpAxis::NegZ => [x, -z, y],
            UpAxis::X => [-y, x, z],
            UpAxis::NegX => [y, -x, z],
        }
    }

    /// A training-frame point in the user's frame: the inverse of [`UpAxis::to_training`].
    pub fn from_training(self, p: &Point) -> Point {
        let [x, y, z] = *p;
        match self {
            UpAxis::Y => [x, y, z],
            UpAxis::NegY => [x, -y, -z],
            UpAxis::Z => [x, -z, y],
            UpAxis::NegZ => [x, z, -y],
            UpAxis::X => [y, -x, z],
            UpAxis::NegX => [-y, x, z],
        }
    }

    /// The rotation matrix of [`UpAxis::to_training`] (row-major, `p_train = M · p_user`).
    pub fn matrix(self) -> nalgebra::Matrix3<f64> {
        let col = |e: Point| {
            let v = self.to_training(&e);
            nalgebra::Vector3::new(v[0] as f64, v[1] as f64, v[2] as f64)
        };
        nalgebra::Matrix3::from_columns(&[
            col([1.0, 0.0, 0.0]),
            col([0.0, 1.0, 0.0]),
            col([0.0, 0.0, 1.0]),
        ])
    }
}

impl FromStr for UpAxis {
    type Err = DataError;

    fn from_str(s: &str) -> Result<Self, DataError> {
        let s = s.trim().to_lowercase();
        let s = s.strip_prefix('+').unwrap_or(&s);
        UpAxis::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                DataError::Invalid(format!(
                    "no up axis '{s}' (expected one of {})",
                    UpAxis::ALL.map(UpAxis::name).join(", ")
                ))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_axis_goes_up_and_back_by_a_proper_rotation() {
        for axis in UpAxis::ALL {
            let up_user: Point = match axis {
                UpAxis::Y => [0.0, 1.0, 0.0],
                UpAxis::NegY => [0.0, -1.0, 0.0],
                UpAxis::Z => [0.0, 0.0, 1.0],
                UpAxis::NegZ => [0.0, 0.0, -1.0],
                UpAxis::X => [1.0, 0.0, 0.0],
                UpAxis::NegX => [-1.0, 0.0, 0.0],
            };
            assert_eq!(axis.to_training(&up_user), [0.0, 1.0, 0.0], "{axis:?}");
            let p = [0.3, -1.7, 2.5];
            assert_eq!(axis.from_training(&axis.to_training(&p)), p, "{axis:?}");
            let m = axis.matrix();
            assert!(
                (m.determinant() - 1.0).abs() < 1e-12,
                "{axis:?} is not a rotation"
            );
            assert!((m * m.transpose() - nalgebra::Matrix3::identity()).norm() < 1e-12);
            assert_eq!(axis.name().parse::<UpAxis>().unwrap(), axis);
        }
        // Blender's front (−Y, Z up) is the training frame's front (+Z).
        assert_eq!(UpAxis::Z.to_training(&[0.0, -1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!("+Z".parse::<UpAxis>().unwrap(), UpAxis::Z);
        assert!(
            "w".parse::<UpAxis>()
                .unwrap_err()
                .to_string()
                .contains("-z")
        );
    }
}
