//! Poses as differentiable tensor ops: quaternion (w first) → rotation matrix, applying poses to
//! clouds, mirroring across a plane.

use burn::prelude::*;

/// Normalises quaternions to unit length.
///
/// # Shapes
/// - q: `[..., 4]` → `[..., 4]`
pub fn normalize_quaternion<const D: usize>(q: Tensor<D>) -> Tensor<D> {
    let norm = q.clone().square().sum_dim(D - 1).sqrt().clamp_min(1e-8);
    q / norm
}

/// Rotation matrices of unit quaternions `[w, x, y, z]` (row-major `R[i][j]`).
///
/// # Shapes
/// - q: `[N, 4]` → `[N, 3, 3]`
pub fn quaternion_to_matrix(q: Tensor<2>) -> Tensor<3> {
    let [n, _] = q.dims();
    let c = |i: usize| q.clone().slice([0..n, i..i + 1]);
    let (w, x, y, z) = (c(0), c(1), c(2), c(3));
    let two = |a: Tensor<2>, b: Tensor<2>| (a * b).mul_scalar(2.0);
    let one = || Tensor::<2>::ones([n, 1], &q.device());
    let entries = vec![
        one() - two(y.clone(), y.clone()) - two(z.clone(), z.clone()),
        two(x.clone(), y.clone()) - two(z.clone(), w.clone()),
        two(x.clone(), z.clone()) + two(y.clone(), w.clone()),
        two(x.clone(), y.clone()) + two(z.clone(), w.clone()),
        one() - two(x.clone(), x.clone()) - two(z.clone(), z.clone()),
        two(y.clone(), z.clone()) - two(x.clone(), w.clone()),
        two(x.clone(), z.clone()) - two(y.clone(), w.clone()),
        two(y.clone(), z.clone()) + two(x.clone(), w.clone()),
        one() - two(x.clone(), x) - two(y.clone(), y),
    ];
    Tensor::cat(entries, 1).reshape([n, 3, 3])
}

/// Applies poses `[t, q]` to point clouds: `R · p + t`.
///
/// # Shapes
/// - points: `[N, P, 3]`, poses: `[N, 7]` → `[N, P, 3]`
pub fn apply_pose(points: Tensor<3>, poses: Tensor<2>) -> Tensor<3> {
    let [n, _] = poses.dims();
    let t = poses.clone().slice([0..n, 0..3]).unsqueeze_dim::<3>(1);
    let r = quaternion_to_matrix(normalize_quaternion(poses.slice([0..n, 3..7])));
    rotate(points, r) + t
}

/// Rotates clouds: `R · p` for each point (as `p · Rᵀ`).
///
/// # Shapes
/// - points: `[N, P, 3]`, r: `[N, 3, 3]` → `[N, P, 3]`
pub fn rotate(points: Tensor<3>, r: Tensor<3>) -> Tensor<3> {
    points.matmul(r.swap_dims(1, 2))
}

/// Mirrors points across planes `n · x + d = 0`: `x − 2 (n · x + d) n`.
///
/// # Shapes
/// - points: `[B, P, 3]`, planes: `[B, 4]` → `[B, P, 3]`
pub fn mirror(points: Tensor<3>, planes: Tensor<2>) -> Tensor<3> {
    let [b, _] = planes.dims();
    let n = planes.clone().slice([0..b, 0..3]).unsqueeze_dim::<3>(1); // [B,1,3]
    let d = planes.slice([0..b, 3..4]).unsqueeze_dim::<3>(1); // [B,1,1]
    let dist = (points.clone() * n.clone()).sum_dim(2) + d; // [B,P,1]
    points - n * dist.mul_scalar(2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Quaternion, UnitQuaternion};

    fn to_vec<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn quaternion_matrix_matches_nalgebra() {
        let device = Device::default();
        let qs = [
            [0.9f32, 0.1, -0.3, 0.2],
            [0.1, 0.7, 0.7, -0.1],
            [1.0, 0.0, 0.0, 0.0],
        ];
        let flat: Vec<f32> = qs.iter().flatten().copied().collect();
        let q = crate::input::float(&flat, [3, 4], &device);
        let m = to_vec(quaternion_to_matrix(normalize_quaternion(q)));
        for (k, qv) in qs.iter().enumerate() {
            let uq = UnitQuaternion::from_quaternion(Quaternion::new(
                qv[0] as f64,
                qv[1] as f64,
                qv[2] as f64,
                qv[3] as f64,
            ));
            let r = uq.to_rotation_matrix();
            for i in 0..3 {
                for j in 0..3 {
                    assert!(
                        (m[k * 9 + i * 3 + j] as f64 - r[(i, j)]).abs() < 1e-5,
                        "q{k} R[{i}][{j}]"
                    );
                }
            }
        }
    }

    #[test]
    fn apply_pose_matches_fit_data_pose() {
        let device = Device::default();
        let pose = fit_data::Pose {
            t: [0.1, -0.2, 0.3],
            q: [0.8, 0.2, -0.4, 0.4],
        };
        let pose = fit_data::Pose::from_array(&pose.to_array());
        let pts = vec![[0.5f32, 0.1, -0.3], [1.0, 2.0, 3.0]];
        let want = pose.apply(&pts);
        let got = to_vec(apply_pose(
            crate::input::float(
                &pts.iter().flatten().copied().collect::<Vec<_>>(),
                [1, 2, 3],
                &device,
            ),
            crate::input::float(&pose.to_array(), [1, 7], &device),
        ));
        for (a, b) in want.iter().flatten().zip(&got) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn mirror_across_a_plane() {
        let device = Device::default();
        let pts = crate::input::float(&[0.25, 1.0, 2.0, -1.0, 0.0, 0.0], [1, 2, 3], &device);
        let plane = crate::input::float(&[1.0, 0.0, 0.0, -0.5], [1, 4], &device); // x = 0.5
        let got = to_vec(mirror(pts, plane));
        let want = [0.75, 1.0, 2.0, 2.0, 0.0, 0.0];
        for (a, b) in want.iter().zip(&got) {
            assert!((a - b).abs() < 1e-6, "{got:?}");
        }
    }
}
