//! Nearest neighbours on a cubecl device (wgpu, Vulkan, Metal, CUDA): a `#[cube]` kernel behind
//! a Burn backend extension ([`NearestOps`]), so the Chamfer terms of the loss do not read every
//! cloud back to the host for the k-d tree at every step.
//!
//! Only the **indices** come from the kernel; [`crate::chamfer::chamfer_nn`] gathers the
//! neighbours and computes the distances with ordinary tensor ops, so the gradient is the one
//! the autodiff graph already has and no custom backward is needed. The CPU backends keep the
//! k-d tree (`fit_data::nn`), which is faster there.
//!
//! The kernel is brute force, one thread per query point looping over its cloud's points: the
//! clouds of one Chamfer call are a few hundred to tens of thousands of points, and nothing but
//! the inputs and the `[B, N]` indices is ever allocated — no `[B, N, M]` distance matrix — so no
//! buffer grows past the clouds themselves (Mesa's lavapipe refuses buffers over ~128–256 MB;
//! the largest calls, L_s and L_sym at the paper's sizes, read two clouds of up to
//! 8 × 20 000 points, 1.9 MB each).
//! Invalid (padding) target points are moved out of reach by the caller; ties go to the lowest
//! index.

use burn::backend::cubecl::dtype_to_storage_type;
use burn::backend::tensor::{FloatTensor, IntTensor};
use burn::backend::{Backend, DispatchDevice, backend_extension};
use burn::prelude::{Device, Int, Tensor};
use burn::tensor::{IntDType, Shape};
use burn_cubecl::CubeBackend;
use burn_cubecl::kernel::into_contiguous;
use burn_cubecl::ops::numeric::empty_device_contiguous_dtype;
use cubecl::calculate_cube_count_elemwise;
use cubecl::prelude::CubeDim;

/// Nearest-neighbour indices computed on the device.
#[backend_extension(Cube)]
pub trait NearestOps: Backend {
    /// For each point of `from` (`[B, N, 3]`), the index in `0..M` of its nearest point in
    /// `to` (`[B, M, 3]`, `M ≥ 1`) of the same batch row, by squared Euclidean distance; ties go
    /// to the lowest index. Returns `[B, N]` integers of `out_dtype`.
    fn nearest_indices(
        from: FloatTensor<Self>,
        to: FloatTensor<Self>,
        out_dtype: IntDType,
    ) -> IntTensor<Self>;
}

/// The `#[cube]` source (one for every cubecl runtime), apart from Burn's tensor names.
mod kernel {
    use cubecl::prelude::*;

    /// One thread per query point `q` of `from` (flat `[B·N]`): the first index `j` of its row
    /// of `to` with the smallest squared distance.
    #[cube(launch_unchecked)]
    pub fn nearest_kernel<F: Float, I: Int>(
        from: &Tensor<F>,
        to: &Tensor<F>,
        out: &mut Tensor<I>,
        n: usize,
        m: usize,
        #[define(F, I)] _dtypes: [ElemType; 2],
    ) {
        let q = ABSOLUTE_POS;
        if q >= out.len() {
            terminate!();
        }
        let (x, y, z) = (from[q * 3], from[q * 3 + 1], from[q * 3 + 2]);
        let base = (q / n) * m;
        let dx = to[base * 3] - x;
        let dy = to[base * 3 + 1] - y;
        let dz = to[base * 3 + 2] - z;
        let mut best = dx * dx + dy * dy + dz * dz;
        let mut best_j = 0usize;
        for j in 1..m {
            let o = (base + j) * 3;
            let dx = to[o] - x;
            let dy = to[o + 1] - y;
            let dz = to[o + 2] - z;
            let d = dx * dx + dy * dy + dz * dz;
            if d < best {
                best = d;
                best_j = j;
            }
        }
        out[q] = I::cast_from(best_j);
    }
}

impl NearestOps for CubeBackend {
    fn nearest_indices(
        from: FloatTensor<Self>,
        to: FloatTensor<Self>,
        out_dtype: IntDType,
    ) -> IntTensor<Self> {
        let (from, to) = (into_contiguous(from), into_contiguous(to));
        let [b, n, _] = from.meta.shape().dims();
        let [_, m, _] = to.meta.shape().dims();
        let out_dtype: burn::tensor::DType = out_dtype.into();
        let out = empty_device_contiguous_dtype(
            from.client.clone(),
            from.device.clone(),
            Shape::new([b, n]),
            out_dtype,
        );
        let units = b * n;
        if units == 0 {
            return out;
        }
        assert!(m > 0, "nearest_indices: the target clouds are empty");
        let cube_dim = CubeDim::new(&from.client, units);
        let cube_count = calculate_cube_count_elemwise(&from.client, units, cube_dim);
        let dtypes = [
            dtype_to_storage_type(from.dtype),
            dtype_to_storage_type(out_dtype),
        ];
        // SAFETY: every index the kernel reads is below `B·N·3` (from) or `B·M·3` (to) for the
        // contiguous inputs of these shapes, and it writes `out[q]` only for `q < B·N`.
        unsafe {
            kernel::nearest_kernel::launch_unchecked(
                &out.client,
                cube_count,
                cube_dim,
                from.into_tensor_arg(),
                to.into_tensor_arg(),
                out.clone().into_tensor_arg(),
                n,
                m,
                dtypes,
            );
        }
        out
    }
}

/// Whether `device` runs on cubecl, where [`nearest_indices`] uses the kernel.
pub fn on_cube(device: &Device) -> bool {
    matches!(
        device.clone().inner().as_dispatch(),
        DispatchDevice::Cube(_)
    )
}

/// For each point of `from`, the index of its nearest point of `to` in the same row, computed on
/// the device (see the module docs). Both tensors are taken without their autodiff graph.
///
/// # Shapes
/// - from: `[B, N, 3]`, to: `[B, M, 3]` with `M ≥ 1` → `[B, N]`
pub fn nearest_indices(from: Tensor<3>, to: Tensor<3>) -> Tensor<2, Int> {
    let dtype = from.device().settings().int_dtype;
    Tensor::from_dispatch(<burn::backend::Dispatch as NearestOps>::nearest_indices(
        from.inner().into_dispatch(),
        to.inner().into_dispatch(),
        dtype,
    ))
}
