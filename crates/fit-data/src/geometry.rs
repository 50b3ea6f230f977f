//! Points, rigid poses and mirror planes on the CPU (f32 storage, f64 arithmetic where it matters).
//!
//! Pose convention (as in DGL's prepared PartNet data): `[tx, ty, tz, qw, qx, qy, qz]`, a unit
//! quaternion with **w first**, and `p_shape = R · p_canonical + t`.

use nalgebra::{Matrix3, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// A 3D point.
pub type Point = [f32; 3];

/// A rigid transform: rotation (unit quaternion) then translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Translation.
    pub t: [f32; 3],
    /// Unit quaternion, `[w, x, y, z]`.
    pub q: [f32; 4],
}

impl Pose {
    /// The identity pose.
    pub const IDENTITY: Pose = Pose {
        t: [0.0; 3],
        q: [1.0, 0.0, 0.0, 0.0],
    };

    /// Builds a pose from a rotation matrix (columns = canonical axes in the target frame) and a
    /// translation. The quaternion is normalised and put in the `w ≥ 0` hemisphere.
    pub fn from_rotation(r: &Matrix3<f64>, t: Vector3<f64>) -> Pose {
        let uq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
        let mut q = [uq.w, uq.i, uq.j, uq.k];
        if q[0] < 0.0 {
            q.iter_mut().for_each(|c| *c = -*c);
        }
        Pose {
            t: [t.x as f32, t.y as f32, t.z as f32],
            q: q.map(|c| c as f32),
        }
    }

    /// The pose as the 7 numbers `[tx, ty, tz, qw, qx, qy, qz]`.
    pub fn to_array(&self) -> [f32; 7] {
        [
            self.t[0], self.t[1], self.t[2], self.q[0], self.q[1], self.q[2], self.q[3],
        ]
    }

    /// Reads `[tx, ty, tz, qw, qx, qy, qz]`; the quaternion is normalised.
    pub fn from_array(a: &[f32]) -> Pose {
        let n = (a[3] * a[3] + a[4] * a[4] + a[5] * a[5] + a[6] * a[6])
            .sqrt()
            .max(1e-12);
        Pose {
            t: [a[0], a[1], a[2]],
            q: [a[3] / n, a[4] / n, a[5] / n, a[6] / n],
        }
    }

    /// The rotation matrix of this pose.
    pub fn rotation(&self) -> Matrix3<f64> {
        let q = self.q.map(f64::from);
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
            .to_rotation_matrix()
            .into_inner()
    }

    /// Applies the pose to points: `R · p + t`.
    pub fn apply(&self, points: &[Point]) -> Vec<Point> {
        let r = self.rotation();
        let t = Vector3::new(self.t[0] as f64, self.t[1] as f64, self.t[2] as f64);
        points.iter().map(|p| to_point(r * to_vec(p) + t)).collect()
    }

    /// Applies the inverse pose: `Rᵀ · (p − t)`.
    pub fn apply_inverse(&self, points: &[Point]) -> Vec<Point> {
        let rt = self.rotation().transpose();
        let t = Vector3::new(self.t[0] as f64, self.t[1] as f64, self.t[2] as f64);
        points
            .iter()
            .map(|p| to_point(rt * (to_vec(p) - t)))
            .collect()
    }
}

/// A point as an f64 vector.
pub fn to_vec(p: &Point) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// An f64 vector as a point.
pub fn to_point(v: Vector3<f64>) -> Point {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A mirror plane `n · x + d = 0` with unit normal `n`, stored as `[nx, ny, nz, d]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub n: [f64; 3],
    /// Offset.
    pub d: f64,
}

impl Plane {
    /// A plane through `point` with normal `n` (normalised here).
    pub fn through(n: Vector3<f64>, point: Vector3<f64>) -> Plane {
        let n = n.normalize();
        Plane {
            n: [n.x, n.y, n.z],
            d: -n.dot(&point),
        }
    }

    /// The reflection of `p` across the plane: `p − 2 (n·p + d) n`.
    pub fn mirror_point(&self, p: &Point) -> Point {
        let n = Vector3::from(self.n);
        let v = to_vec(p);
        to_point(v - 2.0 * (n.dot(&v) + self.d) * n)
    }

    /// Mirrors every point.
    pub fn mirror(&self, points: &[Point]) -> Vec<Point> {
        points.iter().map(|p| self.mirror_point(p)).collect()
    }

    /// `[nx, ny, nz, d]` as f32.
    pub fn to_array(&self) -> [f32; 4] {
        [
            self.n[0] as f32,
            self.n[1] as f32,
            self.n[2] as f32,
            self.d as f32,
        ]
    }
}

/// Squared Euclidean distance.
#[inline]
pub fn dist2(a: &Point, b: &Point) -> f32 {
    let (dx, dy, dz) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    dx * dx + dy * dy + dz * dz
}

/// Axis-aligned bounding box `(min, max)` of a non-empty point set.
pub fn bbox(points: &[Point]) -> (Point, Point) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trip_and_unit_quaternion() {
        let r = Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let pose = Pose::from_rotation(&r, Vector3::new(0.1, -0.2, 0.3));
        let n: f32 = pose.q.iter().map(|c| c * c).sum();
        assert!((n - 1.0).abs() < 1e-6);
        assert!(pose.q[0] >= 0.0);
        let pts = vec![[0.5, 0.1, -0.3], [1.0, 2.0, 3.0]];
        let back = pose.apply_inverse(&pose.apply(&pts));
        for (a, b) in pts.iter().zip(&back) {
            assert!(dist2(a, b) < 1e-10);
        }
        assert!((pose.rotation() - r).abs().max() < 1e-6);
    }

    #[test]
    fn mirror_is_an_involution_and_fixes_the_plane() {
        let plane = Plane::through(Vector3::new(1.0, 1.0, 0.0), Vector3::new(0.5, 0.0, 0.0));
        let p = [0.3, -0.7, 0.2];
        let m = plane.mirror_point(&plane.mirror_point(&p));
        assert!(dist2(&p, &m) < 1e-12);
        let on = [0.5, 0.0, 4.0];
        assert!(dist2(&on, &plane.mirror_point(&on)) < 1e-12);
        // x = 0 plane maps x to -x
        let yz = Plane::through(Vector3::x(), Vector3::zeros());
        assert_eq!(yz.mirror_point(&[0.25, 1.0, 2.0]), [-0.25, 1.0, 2.0]);
    }
}
