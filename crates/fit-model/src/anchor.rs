//! Anchored translation (`model.translation = "anchored"`, not in the paper): the predicted
//! translation of a candidate is an attention-weighted, linearly mapped mix of the given
//! parts' translations plus the pose head's offset,
//!
//! `t̂ = Σ_h Σ_j α_hj · (A_h t_j) + Δ`,   `α_h = softmax_j(q_h · k_hj / √d_k)`,
//!
//! with `q` from the candidate's decoder output, `k_j` from given part j's memory and one
//! learned 3 × 3 map `A_h` per head (initialised to `I / H`, so an untrained model anchors at
//! a mean of the given parts). A missing leg can then be placed as a mapped copy of a given
//! sibling (a mirror image is `A = diag(−1, 1, 1)`), instead of being regressed from features
//! that hold the siblings' positions only approximately (see `docs/training.md`).

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::softmax;

/// The anchoring attention and its per-head maps.
#[derive(Module, Debug)]
pub struct AnchorTranslation {
    query: Linear,
    key: Linear,
    /// `[H, 3, 3]` the maps `A_h`, applied as `t · A_hᵀ`.
    maps: Param<Tensor<3>>,
    heads: usize,
}

/// Channels per head of the anchoring attention.
const HEAD_DIM: usize = 16;

impl AnchorTranslation {
    /// `heads` anchoring heads over a model of width `d_model`.
    pub fn new(d_model: usize, heads: usize, device: &Device) -> AnchorTranslation {
        let h = heads.max(1);
        let mut maps = vec![0.0f32; h * 9];
        for m in maps.chunks_exact_mut(9) {
            for i in 0..3 {
                m[i * 4] = 1.0 / h as f32;
            }
        }
        AnchorTranslation {
            query: LinearConfig::new(d_model, h * HEAD_DIM).init(device),
            key: LinearConfig::new(d_model, h * HEAD_DIM).init(device),
            maps: Param::from_tensor(Tensor::from_data(
                burn::tensor::TensorData::new(maps, [h, 3, 3]),
                device,
            )),
            heads: h,
        }
    }

    /// The anchor `Σ_h Σ_j α_hj A_h t_j` of every candidate.
    ///
    /// # Shapes
    /// - q: `[B, C, d]`, memory: `[B, G, d]`, given_t: `[B, G, 3]`, given_pad: `[B, G]`
    ///   (true = padded) → `[B, C, 3]`
    pub fn forward(
        &self,
        q: Tensor<3>,
        memory: Tensor<3>,
        given_t: Tensor<3>,
        given_pad: Tensor<2, Bool>,
    ) -> Tensor<3> {
        let [b, c, _] = q.dims();
        let [_, g, _] = memory.dims();
        let h = self.heads;
        let q = self
            .query
            .forward(q)
            .reshape([b, c, h, HEAD_DIM])
            .swap_dims(1, 2); // [B, H, C, dk]
        let k = self
            .key
            .forward(memory)
            .reshape([b, g, h, HEAD_DIM])
            .swap_dims(1, 2); // [B, H, G, dk]
        let logits = q
            .matmul(k.swap_dims(2, 3))
            .div_scalar((HEAD_DIM as f64).sqrt()); // [B, H, C, G]
        let mask = given_pad.reshape([b, 1, 1, g]).expand([b, h, c, g]);
        let alpha = softmax(logits.mask_fill(mask, -1e9), 3);
        let mapped = given_t.reshape([b, 1, g, 3]).expand([b, h, g, 3]).matmul(
            self.maps
                .val()
                .swap_dims(1, 2)
                .reshape([1, h, 3, 3])
                .expand([b, h, 3, 3]),
        ); // [B, H, G, 3]
        alpha.matmul(mapped).sum_dim(1).reshape([b, c, 3])
    }
}
