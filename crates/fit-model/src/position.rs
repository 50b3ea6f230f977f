//! Part-aware positional encoding (after Zhang et al. 2022, as the paper cites): a vector of an
//! **inter-class** encoding (the index of the part's geometric class within its set) and an
//! **intra-class** encoding (the part's index among the set's parts of that class), each a
//! sinusoid of `dim` channels, **concatenated** to the part feature (not added).
//!
//! The classes come from geometry within the set (see `fit_data::batch::geometric_classes`),
//! so unlabelled user parts get the same encoding. The paper leaves the exact form to its
//! supplement; this choice is recorded in `docs/model.md`.

use burn::prelude::*;
use burn::tensor::TensorData;

/// Sinusoidal encoding of integer indices (`dim` even; `dim = 0` gives an empty encoding).
///
/// # Shapes
/// - index: `[B, S]` → `[B, S, dim]`
pub fn sinusoid(index: Tensor<2, Int>, dim: usize) -> Tensor<3> {
    let [b, s] = index.dims();
    let device = index.device();
    let half = dim / 2;
    let freqs: Vec<f32> = (0..half).map(|k| 1.0 / 10_000f32.powf(2.0 * k as f32 / dim.max(1) as f32)).collect();
    let freqs = Tensor::<3>::from_data(TensorData::new(freqs, [1, 1, half]), &device);
    let angles = index.float().reshape([b, s, 1]) * freqs; // [B,S,half]
    Tensor::cat(vec![angles.clone().sin(), angles.cos()], 2)
}

/// The part-aware encoding `[inter ; intra]`.
///
/// # Shapes
/// - inter, intra: `[B, S]` → `[B, S, 2·dim]`
pub fn part_position_encoding(inter: Tensor<2, Int>, intra: Tensor<2, Int>, dim: usize) -> Tensor<3> {
    Tensor::cat(vec![sinusoid(inter, dim), sinusoid(intra, dim)], 2)
}
