//! Chamfer distance as differentiable tensor ops.
//!
//! Convention (DGL's): squared Euclidean distances, **mean** over each cloud's points in each
//! direction, the two directions **summed**:
//! `d_c(X, Y) = mean_x min_y ‖x − y‖² + mean_y min_x ‖x − y‖²`.
//!
//! - [`chamfer_nn`], used by every loss term: nearest neighbours are found outside the autodiff
//!   graph — with a k-d tree on the CPU, or by the `nearest` kernel on the device when the
//!   tensors live on a cubecl backend (wgpu, Vulkan, Metal, CUDA) — then the neighbours are
//!   gathered and the distances computed with tensor ops. Memory is linear in the points
//!   (whole assemblies of 10 000–20 000 points would need gigabytes for the matrix). The value
//!   equals the dense form, and so does the gradient (the min's gradient flows only through the
//!   arg-min pair in both forms).
//! - [`chamfer_dense`] builds the full distance matrix: the reference of the tests and the
//!   benchmarks.

use burn::prelude::*;
use burn::tensor::TensorData;
use rayon::prelude::*;

use fit_data::nn::NearestIndex;

use crate::input::host_values;

/// Squared distances between every pair of points.
///
/// # Shapes
/// - a: `[N, P, 3]`, b: `[N, Q, 3]` → `[N, P, Q]`
pub fn pairwise_sq_dist(a: Tensor<3>, b: Tensor<3>) -> Tensor<3> {
    let aa = a.clone().square().sum_dim(2); // [N,P,1]
    let bb = b.clone().square().sum_dim(2).swap_dims(1, 2); // [N,1,Q]
    let ab = a.matmul(b.swap_dims(1, 2)); // [N,P,Q]
    (aa + bb - ab.mul_scalar(2.0)).clamp_min(0.0)
}

/// Chamfer distance per pair of clouds, with the dense distance matrix.
///
/// # Shapes
/// - a: `[N, P, 3]`, b: `[N, Q, 3]` → `[N]`
pub fn chamfer_dense(a: Tensor<3>, b: Tensor<3>) -> Tensor<1> {
    let [n, _, _] = a.dims();
    let d = pairwise_sq_dist(a, b);
    let ab = d.clone().min_dim(2).mean_dim(1); // [N,1,1]
    let ba = d.min_dim(1).mean_dim(2); // [N,1,1]
    (ab + ba).reshape([n])
}

/// The weight of each valid point of `from[b]` in its mean, `1 / (valid count)`; 0 when either
/// cloud of the row has no valid point.
fn row_weight(from_valid: &[bool], to_valid: &[bool], b: usize, n: usize, m: usize) -> f32 {
    let count = from_valid[b * n..(b + 1) * n]
        .iter()
        .filter(|&&v| v)
        .count();
    if count > 0 && to_valid[b * m..(b + 1) * m].iter().any(|&v| v) {
        1.0 / count as f32
    } else {
        0.0
    }
}

/// For each valid point of `from[b]`, the flat index `b·M + j` of its nearest valid point in
/// `to[b]`, and the per-point weights `1 / (valid count)` (0 for invalid points). A point
/// flagged in `common` (`[B, N]`, only when `N = M`) is the same point in both clouds, at the
/// same index: it is its own nearest neighbour, at distance 0, and is not searched.
#[allow(clippy::too_many_arguments)]
fn nearest_indices(
    from: &[f32],
    from_valid: &[bool],
    to: &[f32],
    to_valid: &[bool],
    common: Option<&[bool]>,
    b: usize,
    n: usize,
    m: usize,
) -> (Vec<i64>, Vec<f32>) {
    let rows: Vec<(Vec<i64>, Vec<f32>)> = (0..b)
        .into_par_iter()
        .map(|bi| {
            let keep: Vec<usize> = (0..m).filter(|&j| to_valid[bi * m + j]).collect();
            let pts: Vec<fit_data::Point> = keep
                .iter()
                .map(|&j| {
                    let o = (bi * m + j) * 3;
                    [to[o], to[o + 1], to[o + 2]]
                })
                .collect();
            let index = NearestIndex::new(&pts);
            let w = row_weight(from_valid, to_valid, bi, n, m);
            let fallback = (bi * m) as i64;
            (0..n)
                .map(|i| {
                    if !from_valid[bi * n + i] {
                        return (fallback, 0.0);
                    }
                    if common.is_some_and(|c| c[bi * n + i]) {
                        return ((bi * m + i) as i64, w);
                    }
                    let o = (bi * n + i) * 3;
                    match index.nearest(&[from[o], from[o + 1], from[o + 2]]) {
                        Some((k, _)) => ((bi * m + keep[k]) as i64, w),
                        None => (fallback, 0.0),
                    }
                })
                .unzip()
        })
        .collect();
    let mut idx = Vec::with_capacity(b * n);
    let mut wts = Vec::with_capacity(b * n);
    for (i, w) in rows {
        idx.extend(i);
        wts.extend(w);
    }
    (idx, wts)
}

/// One direction: mean over valid `from` points of the squared distance to the nearest valid
/// `to` point, with the neighbours found on the CPU and the distances in tensor ops.
/// `from_host` / `to_host` are the clouds' values already on the host; `common` as in
/// [`nearest_indices`].
fn one_direction(
    from: Tensor<3>,
    from_host: &[f32],
    from_valid: &[bool],
    to: Tensor<3>,
    to_host: &[f32],
    to_valid: &[bool],
    common: Option<&[bool]>,
) -> Tensor<1> {
    let [b, n, _] = from.dims();
    let [_, m, _] = to.dims();
    let device = from.device();
    let (idx, w) = nearest_indices(from_host, from_valid, to_host, to_valid, common, b, n, m);
    let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [b * n]), &device);
    let w = Tensor::<2>::from_data(TensorData::new(w, [b, n]), &device);
    let nn = to.reshape([b * m, 3]).select(0, idx).reshape([b, n, 3]);
    let d = (from - nn).square().sum_dim(2).reshape([b, n]);
    (d * w).sum_dim(1).reshape([b])
}

/// [`one_direction`] with the neighbours found on the device (`nearest.rs`): nothing is read
/// back; the masks are host flags already, so the weights and the offset that puts invalid
/// target points out of reach are uploaded (`B·N + B·M` floats).
#[cfg(feature = "cube")]
fn one_direction_on_device(
    from: Tensor<3>,
    from_valid: &[bool],
    to: Tensor<3>,
    to_valid: &[bool],
) -> Tensor<1> {
    /// Added to the coordinates of invalid target points: no query within the unit box of a
    /// normalised shape finds them while a valid point exists (their weight is 0 otherwise).
    const OUT_OF_REACH: f32 = 1.0e6;
    let [b, n, _] = from.dims();
    let [_, m, _] = to.dims();
    let device = from.device();
    if b * n == 0 || m == 0 {
        return Tensor::zeros([b], &device);
    }
    let plain = device.clone().inner();
    let w: Vec<f32> = (0..b)
        .flat_map(|bi| {
            let w = row_weight(from_valid, to_valid, bi, n, m);
            (0..n).map(move |i| if from_valid[bi * n + i] { w } else { 0.0 })
        })
        .collect();
    let w = Tensor::<2>::from_data(TensorData::new(w, [b, n]), &device);
    let away: Vec<f32> = to_valid
        .iter()
        .map(|&v| if v { 0.0 } else { OUT_OF_REACH })
        .collect();
    let away = Tensor::<3>::from_data(TensorData::new(away, [b, m, 1]), &plain);
    let idx = crate::nearest::nearest_indices(from.clone(), to.clone().inner() + away);
    let rows = Tensor::<1, Int>::arange(0..b as i64, &plain)
        .mul_scalar(m as i64)
        .reshape([b, 1]);
    let idx = (idx + rows).reshape([b * n]);
    let nn = to.reshape([b * m, 3]).select(0, idx).reshape([b, n, 3]);
    let d = (from - nn).square().sum_dim(2).reshape([b, n]);
    (d * w).sum_dim(1).reshape([b])
}

/// Chamfer distance between masked clouds, neighbours by k-d tree (see the module docs).
/// `x_valid` / `y_valid` are row-major `[B, N]` / `[B, M]` flags; a cloud with no valid point
/// contributes 0.
///
/// # Shapes
/// - x: `[B, N, 3]`, y: `[B, M, 3]` → `[B]`
pub fn chamfer_nn(x: Tensor<3>, x_valid: &[bool], y: Tensor<3>, y_valid: &[bool]) -> Tensor<1> {
    chamfer_nn_sharing(x, x_valid, y, y_valid, None)
}

/// [`chamfer_nn`] of two clouds that share some points: `common[b·N + i]` says that point `i`
/// of row `b` is the same point in `x` and `y` (equal coordinates; `x` and `y` have the same
/// number of points). Such a point is its own nearest neighbour in the other cloud, at
/// distance 0, so it is not searched; value and gradient are [`chamfer_nn`]'s (a search finds
/// a point at distance 0 too, whose term and gradient are 0 either way). L_s compares two
/// assemblies that share their given parts: most of their points.
///
/// # Shapes
/// - x, y: `[B, N, 3]` → `[B]`
pub fn chamfer_nn_sharing(
    x: Tensor<3>,
    x_valid: &[bool],
    y: Tensor<3>,
    y_valid: &[bool],
    common: Option<&[bool]>,
) -> Tensor<1> {
    #[cfg(feature = "cube")]
    if crate::nearest::on_cube(&x.device()) {
        return one_direction_on_device(x.clone(), x_valid, y.clone(), y_valid)
            + one_direction_on_device(y, y_valid, x, x_valid);
    }
    if let Some(c) = common {
        assert!(
            x.dims() == y.dims() && c.len() == x_valid.len(),
            "common points need equal shapes"
        );
    }
    // Each cloud is read back from the device once and serves both directions.
    let (xh, yh) = (host_values(x.clone()), host_values(y.clone()));
    one_direction(x.clone(), &xh, x_valid, y.clone(), &yh, y_valid, common)
        + one_direction(y, &yh, y_valid, x, &xh, x_valid, common)
}

/// [`chamfer_nn`]`(x, mirror(x))`: the Chamfer distance between each cloud and its own mirror
/// image across `planes` (L_sym), as twice one direction.
///
/// A mirror image `M` is an isometry and its own inverse, so `‖x − M(y)‖ = ‖M(x) − y‖` for
/// every pair: the direction from `M(X)` to `X` pairs the same points at the same squared
/// distances as the direction from `X` to `M(X)`, as functions of the points (not only in
/// value), and so has the same gradient. One direction — one tree over `X`, queried at
/// `M(X)` — gives the value and gradient of both with half the queries; they differ from
/// [`chamfer_nn`]'s by rounding only (and the choice between equidistant neighbours). At the
/// paper's sizes L_sym asked about 22 000 of a sample's 26 000 queries (docs/performance.md).
///
/// # Shapes
/// - x: `[B, N, 3]`, planes: `[B, 4]` (unit normal, offset) → `[B]`
pub fn chamfer_nn_mirror(x: Tensor<3>, x_valid: &[bool], planes: Tensor<2>) -> Tensor<1> {
    let mirrored = crate::geometry::mirror(x.clone(), planes);
    #[cfg(feature = "cube")]
    if crate::nearest::on_cube(&x.device()) {
        return one_direction_on_device(mirrored, x_valid, x, x_valid).mul_scalar(2.0);
    }
    let (mh, xh) = (host_values(mirrored.clone()), host_values(x.clone()));
    one_direction(mirrored, &mh, x_valid, x, &xh, x_valid, None).mul_scalar(2.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn cloud(n: usize, seed: u64) -> Vec<fit_data::Point> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| [rng.random(), rng.random(), rng.random()])
            .collect()
    }

    fn tensor(pts: &[fit_data::Point], device: &Device) -> Tensor<3> {
        crate::input::float(
            &pts.iter().flatten().copied().collect::<Vec<_>>(),
            [1, pts.len(), 3],
            device,
        )
    }

    fn scalar(t: Tensor<1>) -> f64 {
        t.into_data().try_to_vec::<f32>().unwrap()[0] as f64
    }

    #[test]
    fn dense_and_nn_equal_the_double_loop() {
        let device = Device::default();
        let (a, b) = (cloud(120, 1), cloud(90, 2));
        let reference = fit_data::chamfer::chamfer_dense(&a, &b);
        let dense = scalar(chamfer_dense(tensor(&a, &device), tensor(&b, &device)));
        let nn = scalar(chamfer_nn(
            tensor(&a, &device),
            &[true; 120],
            tensor(&b, &device),
            &[true; 90],
        ));
        assert!((dense - reference).abs() < 1e-5, "{dense} vs {reference}");
        assert!((nn - reference).abs() < 1e-6, "{nn} vs {reference}");
        assert!(scalar(chamfer_dense(tensor(&a, &device), tensor(&a, &device))) < 1e-6);
        let swapped = scalar(chamfer_dense(tensor(&b, &device), tensor(&a, &device)));
        assert!((swapped - dense).abs() < 1e-6);
        let mut rev = a.clone();
        rev.reverse();
        assert!(
            (scalar(chamfer_dense(tensor(&rev, &device), tensor(&b, &device))) - dense).abs()
                < 1e-6
        );
    }

    #[test]
    fn masked_points_are_ignored() {
        let device = Device::default();
        let (a, b) = (cloud(50, 3), cloud(40, 4));
        let reference = fit_data::chamfer::chamfer_dense(&a[..30], &b[..25]);
        let mut va = vec![true; 50];
        va[30..].iter_mut().for_each(|v| *v = false);
        let mut vb = vec![true; 40];
        vb[25..].iter_mut().for_each(|v| *v = false);
        let nn = scalar(chamfer_nn(
            tensor(&a, &device),
            &va,
            tensor(&b, &device),
            &vb,
        ));
        assert!((nn - reference).abs() < 1e-6, "{nn} vs {reference}");
    }

    #[test]
    fn nn_gradient_equals_dense_gradient() {
        let device = Device::default().autodiff();
        let (a, b) = (cloud(60, 5), cloud(45, 6));
        let grads_of = |nn: bool| {
            let x = tensor(&a, &device).require_grad();
            let y = tensor(&b, &device).require_grad();
            let loss = if nn {
                chamfer_nn(x.clone(), &[true; 60], y.clone(), &[true; 45])
            } else {
                chamfer_dense(x.clone(), y.clone())
            };
            let g = loss.sum().backward();
            let gx: Vec<f32> = x.grad(&g).unwrap().into_data().try_to_vec().unwrap();
            let gy: Vec<f32> = y.grad(&g).unwrap().into_data().try_to_vec().unwrap();
            (gx, gy)
        };
        let (dx, dy) = grads_of(false);
        let (nx, ny) = grads_of(true);
        for (p, q) in dx.iter().chain(&dy).zip(nx.iter().chain(&ny)) {
            assert!((p - q).abs() < 1e-4, "{p} vs {q}");
        }
    }

    /// One direction doubled gives both directions' value and gradient, with masked points
    /// and two rows whose planes differ (an oblique one included).
    #[test]
    fn mirror_chamfer_equals_both_directions() {
        let device = Device::default().autodiff();
        let pts: Vec<_> = cloud(70, 10).into_iter().chain(cloud(70, 11)).collect();
        let mut valid = vec![true; 140];
        valid[60..70].iter_mut().for_each(|v| *v = false);
        valid[135..].iter_mut().for_each(|v| *v = false);
        let s = 1.0 / 3f32.sqrt();
        let planes = crate::input::float(&[1.0, 0.0, 0.0, -0.5, s, s, -s, -0.1], [2, 4], &device);
        let run = |halved: bool| {
            let x = crate::input::float(
                &pts.iter().flatten().copied().collect::<Vec<_>>(),
                [2, 70, 3],
                &device,
            )
            .require_grad();
            let loss = if halved {
                chamfer_nn_mirror(x.clone(), &valid, planes.clone())
            } else {
                let m = crate::geometry::mirror(x.clone(), planes.clone());
                chamfer_nn(x.clone(), &valid, m, &valid)
            };
            let value: Vec<f32> = loss.clone().into_data().try_to_vec().unwrap();
            let g = loss.sum().backward();
            let gx: Vec<f32> = x.grad(&g).unwrap().into_data().try_to_vec().unwrap();
            (value, gx)
        };
        let (v_both, g_both) = run(false);
        let (v_half, g_half) = run(true);
        assert!(v_both.iter().all(|&v| v > 1e-2), "{v_both:?}");
        for (p, q) in v_both.iter().zip(&v_half) {
            assert!((p - q).abs() < 1e-6, "{p} vs {q}");
        }
        assert!(g_both.iter().any(|g| g.abs() > 1e-3));
        for (p, q) in g_both.iter().zip(&g_half) {
            assert!((p - q).abs() < 1e-5, "{p} vs {q}");
        }
        // The masked points get no gradient.
        assert!(g_half[60 * 3..70 * 3].iter().all(|&g| g == 0.0));
    }

    /// Points common to both clouds, skipped by the search, give the searched value and
    /// gradients bit for bit (two assemblies that share a prefix of points, as L_s's do).
    #[test]
    fn common_points_give_the_searched_value_and_gradients() {
        let device = Device::default().autodiff();
        let shared = cloud(80, 7);
        let (a, b) = (cloud(30, 8), cloud(30, 9));
        let x_pts: Vec<_> = shared.iter().chain(&a).copied().collect();
        let y_pts: Vec<_> = shared.iter().chain(&b).copied().collect();
        let mut valid = vec![true; 110];
        valid[75..80].iter_mut().for_each(|v| *v = false);
        let common: Vec<bool> = (0..110).map(|i| i < 80 && valid[i]).collect();
        let run = |common: Option<&[bool]>| {
            let x = tensor(&x_pts, &device).require_grad();
            let y = tensor(&y_pts, &device).require_grad();
            let loss = chamfer_nn_sharing(x.clone(), &valid, y.clone(), &valid, common);
            let value = loss
                .clone()
                .into_data()
                .iter::<f32>()
                .next()
                .unwrap()
                .to_bits();
            let g = loss.sum().backward();
            let bits = |t: Tensor<3>| -> Vec<u32> {
                t.grad(&g)
                    .unwrap()
                    .into_data()
                    .iter::<f32>()
                    .map(f32::to_bits)
                    .collect()
            };
            (value, bits(x), bits(y))
        };
        let searched = run(None);
        assert!(
            f32::from_bits(searched.0) > 1e-3,
            "the other points are apart"
        );
        assert_eq!(run(Some(&common)), searched);
    }
}
