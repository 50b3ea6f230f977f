//! fit-data batches as tensors on a device.

use burn::prelude::*;
use burn::tensor::TensorData;
use fit_data::batch::Batch;

/// What the model sees.
#[derive(Debug, Clone)]
pub struct FitInput {
    /// `[B, G, n, 3]` given parts at their poses (shape frame).
    pub given_points: Tensor<4>,
    /// `[B, G, 7]` given parts' poses `[t, q]`.
    pub given_poses: Tensor<3>,
    /// `[B, G]` true for padded slots.
    pub given_pad: Tensor<2, Bool>,
    /// `[B, G]` class index of each given part within the set.
    pub given_inter: Tensor<2, Int>,
    /// `[B, G]` index of each given part within its class.
    pub given_intra: Tensor<2, Int>,
    /// `[B, C, n, 3]` candidates in their canonical frames.
    pub cand_points: Tensor<4>,
    /// `[B, C]` true for padded slots.
    pub cand_pad: Tensor<2, Bool>,
    /// `[B, C]` class index of each candidate within the toolkit.
    pub cand_inter: Tensor<2, Int>,
    /// `[B, C]` index of each candidate within its class.
    pub cand_intra: Tensor<2, Int>,
}

pub(crate) fn float<const D: usize>(v: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v.to_vec(), shape), device)
}

fn int<const D: usize>(v: &[i64], shape: [usize; D], device: &Device) -> Tensor<D, Int> {
    Tensor::from_data(TensorData::new(v.to_vec(), shape), device)
}

fn pad(mask: &[f32], shape: [usize; 2], device: &Device) -> Tensor<2, Bool> {
    let padded: Vec<bool> = mask.iter().map(|&m| m < 0.5).collect();
    Tensor::from_data(TensorData::new(padded, shape), device)
}

impl FitInput {
    /// Moves a batch's model inputs to `device`.
    pub fn from_batch(b: &Batch, device: &Device) -> FitInput {
        let (bs, g, c, n) = (b.size, b.max_given, b.max_candidates, b.points);
        FitInput {
            given_points: float(&b.given_points, [bs, g, n, 3], device),
            given_poses: float(&b.given_poses, [bs, g, 7], device),
            given_pad: pad(&b.given_mask, [bs, g], device),
            given_inter: int(&b.given_inter, [bs, g], device),
            given_intra: int(&b.given_intra, [bs, g], device),
            cand_points: float(&b.cand_points, [bs, c, n, 3], device),
            cand_pad: pad(&b.cand_mask, [bs, c], device),
            cand_inter: int(&b.cand_inter, [bs, c], device),
            cand_intra: int(&b.cand_intra, [bs, c], device),
        }
    }
}
