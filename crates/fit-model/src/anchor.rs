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
//!
//! `model.translation = "relational"` mixes two kinds of heads: the even heads as above
//! (softmax weights: a *mean* of the given parts), the odd heads with independent sigmoid
//! gates `g_hj = σ(q_h · k_hj / √d_k)` (a gated *sum*, initialised with `A_h = 0`). A sum can
//! count: when a group of identical parts is laid out symmetrically about the shape's centre
//! (the prepared frame's origin: four legs, two arms, a row of slats), the missing member's
//! horizontal position is minus the sum of the given members', `A = diag(−1, 0, −1)` over a
//! gate that is open on the candidate's siblings — a linear function of the given poses that a
//! mean over a softmax cannot express, whatever the number of siblings.

use burn::module::Param;
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{sigmoid, softmax};

/// The anchoring attention and its per-head maps.
#[derive(Module, Debug)]
pub struct AnchorTranslation {
    query: Linear,
    key: Linear,
    /// `[H, 3, 3]` the maps `A_h`, applied as `t · A_hᵀ`.
    maps: Param<Tensor<3>>,
    heads: usize,
    /// Odd heads gate with sigmoids (a sum) instead of a softmax (a mean).
    gated: bool,
}

/// Channels per head of the anchoring attention.
const HEAD_DIM: usize = 16;

impl AnchorTranslation {
    /// `heads` anchoring heads over a model of width `d_model`; with `gated`, the odd heads
    /// are sigmoid-gated sums (`translation = "relational"`).
    pub fn new(d_model: usize, heads: usize, gated: bool, device: &Device) -> AnchorTranslation {
        let h = heads.max(1);
        let softmax_heads = if gated { h.div_ceil(2) } else { h };
        let mut maps = vec![0.0f32; h * 9];
        for (head, m) in maps.chunks_exact_mut(9).enumerate() {
            if gated && head % 2 == 1 {
                continue;
            }
            for i in 0..3 {
                m[i * 4] = 1.0 / softmax_heads as f32;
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
            gated,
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
        let mean = softmax(logits.clone().mask_fill(mask.clone(), -1e9), 3);
        let alpha = if self.gated {
            // Even heads keep the softmax, odd heads take independent gates.
            let sum = sigmoid(logits).mask_fill(mask, 0.0);
            let odd: Vec<f32> = (0..h).map(|i| (i % 2) as f32).collect();
            let odd = Tensor::<1>::from_floats(odd.as_slice(), &sum.device()).reshape([1, h, 1, 1]);
            mean.clone() + (sum - mean) * odd
        } else {
            mean
        };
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

#[cfg(test)]
mod tests {
    use super::*;

    fn tensor<const D: usize>(values: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
        crate::input::float(values, shape, device)
    }

    /// Three given parts (the last one padding, at a far-away translation) and two candidates.
    fn inputs(device: &Device) -> (Tensor<3>, Tensor<3>, Tensor<3>, Tensor<2, Bool>) {
        let d = 8;
        let q = tensor(
            &(0..2 * d).map(|i| i as f32 * 0.1).collect::<Vec<_>>(),
            [1, 2, d],
            device,
        );
        let memory = tensor(
            &(0..3 * d)
                .map(|i| (i as f32 * 0.37).sin())
                .collect::<Vec<_>>(),
            [1, 3, d],
            device,
        );
        let t = tensor(
            &[0.3, 0.1, -0.2, -0.1, 0.1, 0.25, 9.0, 9.0, 9.0],
            [1, 3, 3],
            device,
        );
        let pad = Tensor::<2, Bool>::from_data(
            burn::tensor::TensorData::new(vec![false, false, true], [1, 3]),
            device,
        );
        (q, memory, t, pad)
    }

    fn values(t: Tensor<3>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    #[test]
    fn an_untrained_anchor_is_a_convex_mix_of_the_real_given_parts() {
        let device = Device::default();
        for gated in [false, true] {
            let anchor = AnchorTranslation::new(8, 4, gated, &device);
            let (q, memory, t, pad) = inputs(&device);
            let out = values(anchor.forward(q, memory, t, pad));
            // Each coordinate lies between the two real parts' (the padded part at 9 is
            // ignored), since the softmax heads' maps sum to the identity and the gated heads
            // start at zero.
            for cand in out.chunks_exact(3) {
                for (axis, (lo, hi)) in [(-0.1f32, 0.3f32), (0.1, 0.1), (-0.2, 0.25)]
                    .into_iter()
                    .enumerate()
                {
                    let v = cand[axis];
                    assert!(
                        v >= lo - 1e-5 && v <= hi + 1e-5,
                        "gated {gated}: {v} ∉ [{lo}, {hi}]"
                    );
                }
            }
        }
    }

    #[test]
    fn an_open_gated_head_gives_minus_the_sum_of_the_given_parts() {
        // The rule of a symmetric group: with every gate open and A = diag(−1, 0, −1) the
        // anchor is minus the sum of the real given parts' horizontal translations.
        let device = Device::default();
        let mut anchor = AnchorTranslation::new(8, 2, true, &device);
        let zeros = |shape: [usize; 2]| Tensor::<2>::zeros(shape, &device);
        for linear in [&mut anchor.query, &mut anchor.key] {
            linear.weight = Param::from_tensor(zeros([8, 2 * HEAD_DIM]));
            linear.bias = Some(Param::from_tensor(Tensor::<1>::full(
                [2 * HEAD_DIM],
                3.0,
                &device,
            )));
        }
        let mut maps = vec![0.0f32; 18];
        maps[9] = -1.0;
        maps[17] = -1.0;
        anchor.maps = Param::from_tensor(tensor(&maps, [2, 3, 3], &device));
        let (q, memory, t, pad) = inputs(&device);
        let out = values(anchor.forward(q, memory, t, pad));
        for cand in out.chunks_exact(3) {
            let expected = [-(0.3 - 0.1), 0.0, -(-0.2 + 0.25)];
            for (v, e) in cand.iter().zip(expected) {
                assert!((v - e).abs() < 1e-4, "{cand:?} vs {expected:?}");
            }
        }
    }
}
