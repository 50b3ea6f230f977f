//! PointNet's pass without a graph, run on the host for the flex backend: the per-point MLP
//! over tiles of a cloud's points, each layer one `gemm` call into buffers a thread reuses,
//! and the max pool folded in as the tiles come out.
//!
//! Through flex's tensor ops the same pass materialises every layer of every point of the
//! batch (a `[U·n, 256]` activation is 256 MB for 250 clouds of 1 000 points), and every
//! matrix product allocates its output zeroed and then copies it once more (burn 0.22's
//! `FlexTensor::empty`, `docs/performance.md`): in a `perf` profile of validation, 26 % of the
//! samples were in that allocation. Here a tile of 128 points keeps its activations in a
//! core's cache and nothing is allocated per layer.
//!
//! Each activation is the same sum of products in the same order as flex's (one `gemm` call
//! per layer with the same operands, `k` inside one microkernel pass), then the same bias
//! add and ReLU, so the features and the critical points equal the tensor path's bit for bit
//! (`tests` in `mod.rs`).

use burn::nn::Linear;
use burn::prelude::*;
use rayon::prelude::*;

use crate::input::host_values;

/// Points per tile: at the paper's widths (64, 128, 256) a tile's activations take 230 KB,
/// inside a core's L2 cache.
pub(super) const TILE: usize = 128;

/// One per-point layer on the host: weight `[input, output]` row-major, and bias.
struct Layer {
    weight: Vec<f32>,
    bias: Option<Vec<f32>>,
    input: usize,
    output: usize,
}

/// Whether `device` is flex's, whose tensors live in host memory.
pub(super) fn on_flex(device: &Device) -> bool {
    match device.clone().inner().as_dispatch() {
        #[cfg(feature = "flex")]
        burn::backend::DispatchDevice::Flex(_) => true,
        _ => false,
    }
}

/// The layers' parameters read back once per call (a few hundred KB at the paper's widths).
fn layers(linear: &[Linear]) -> Vec<Layer> {
    linear
        .iter()
        .map(|l| {
            let [input, output] = l.weight.dims();
            Layer {
                weight: host_values(l.weight.val()),
                bias: l.bias.as_ref().map(|b| host_values(b.val())),
                input,
                output,
            }
        })
        .collect()
}

/// The feature size: the last layer's width (3, the coordinates, without layers).
fn width(layers: &[Layer]) -> usize {
    layers.last().map_or(3, |l| l.output)
}

/// Adds `bias` to every row of the row-major `rows` (rows of `bias.len()` values).
fn add_bias(rows: &mut [f32], bias: &[f32]) {
    for row in rows.chunks_exact_mut(bias.len()) {
        row.iter_mut().zip(bias).for_each(|(v, b)| *v += b);
    }
}

/// `out[m × n] = a[m × k] · b[k × n]`, row-major, β = 0: the call this pass makes per layer
/// and tile (with `Parallelism::None`, on the calling thread), public so that
/// `benches/gemm.rs` times exactly this call rather than a copy of it.
///
/// # Panics
/// If a slice is shorter than its shape.
pub fn matmul(
    out: &mut [f32],
    a: &[f32],
    b: &[f32],
    (m, k, n): (usize, usize, usize),
    parallelism: gemm::Parallelism,
) {
    assert!(out.len() >= m * n && a.len() >= m * k && b.len() >= k * n);
    // SAFETY: the asserts above keep every index `gemm` reads or writes (row strides `k` and
    // `n`, column stride 1) inside the three slices; `out` does not alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.as_mut_ptr(),
            1,
            n as isize,
            false,
            a.as_ptr(),
            1,
            k as isize,
            b.as_ptr(),
            1,
            n as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// For each cloud and each feature channel, the maximum over the cloud's points of the last
/// layer's output **before its bias**, and the first point that reaches it (the critical point
/// of that channel). Clouds are row-major `[U, n, 3]`; both results are `[U, d]`.
fn peaks(layers: &[Layer], clouds: &[f32], u: usize, n: usize) -> (Vec<f32>, Vec<i64>) {
    let d = width(layers);
    let widest = layers.iter().map(|l| l.output).max().unwrap_or(3);
    let mut best = vec![f32::NEG_INFINITY; u * d];
    let mut at = vec![0i64; u * d];
    best.par_chunks_mut(d)
        .zip(at.par_chunks_mut(d))
        .enumerate()
        .for_each_init(
            || (vec![0f32; TILE * widest], vec![0f32; TILE * widest]),
            |(x, y), (cloud, (best, at))| {
                for start in (0..n).step_by(TILE) {
                    let rows = TILE.min(n - start);
                    let offset = (cloud * n + start) * 3;
                    x[..rows * 3].copy_from_slice(&clouds[offset..offset + rows * 3]);
                    for (i, layer) in layers.iter().enumerate() {
                        let (input, output) = (layer.input, layer.output);
                        matmul(
                            y,
                            &x[..rows * input],
                            &layer.weight,
                            (rows, input, output),
                            gemm::Parallelism::None,
                        );
                        if i + 1 == layers.len() {
                            break;
                        }
                        let activations = &mut y[..rows * output];
                        if let Some(bias) = &layer.bias {
                            add_bias(activations, bias);
                        }
                        // flex's ReLU: NaN passes through.
                        for v in activations.iter_mut() {
                            if !(v.is_nan() || *v > 0.0) {
                                *v = 0.0;
                            }
                        }
                        std::mem::swap(x, y);
                    }
                    for (r, row) in y[..rows * d].chunks_exact(d).enumerate() {
                        for c in 0..d {
                            if row[c] > best[c] {
                                best[c] = row[c];
                                at[c] = (start + r) as i64;
                            }
                        }
                    }
                }
            },
        );
    (best, at)
}

/// The max-pooled features of `[U, n, 3]` clouds, `[U, d]`, bias included.
pub(super) fn pooled(linear: &[Linear], clouds: Tensor<3>) -> Tensor<2> {
    let [u, n, _] = clouds.dims();
    let device = clouds.device();
    let layers = layers(linear);
    let (mut best, _) = peaks(&layers, &host_values(clouds), u, n);
    let d = width(&layers);
    if let Some(bias) = layers.last().and_then(|l| l.bias.as_ref()) {
        add_bias(&mut best, bias);
    }
    Tensor::from_data(TensorData::new(best, [u, d]), &device)
}

/// Each channel's critical point in `[U, n, 3]` clouds, `[U, d, 1]` (the argmax of the pool).
pub(super) fn critical(linear: &[Linear], clouds: Tensor<3>) -> Tensor<3, Int> {
    let [u, n, _] = clouds.dims();
    let device = clouds.device();
    let layers = layers(linear);
    let (_, at) = peaks(&layers, &host_values(clouds), u, n);
    let d = width(&layers);
    Tensor::from_data(TensorData::new(at, [u, d, 1]), &device)
}
