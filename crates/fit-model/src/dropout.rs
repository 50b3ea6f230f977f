//! Dropout whose masks come from a generator owned by the calling thread, so that two training
//! workers in one process draw exactly the masks their own seeds give.
//!
//! Burn's `nn::Dropout` draws its masks from the backend's generator, and the flex backend has
//! one per process (burn-flex 0.22, `backend.rs`: `static SEED`): two workers stepping at once
//! (`fit-train --devices cpu:0,cpu:1`) interleaved their draws by thread timing, and no two
//! launches were alike (`docs/training.md` section 15). Serialising the forward passes fixed it
//! by making the workers take turns; here the workers' forward passes overlap again (measured no
//! faster on this 2-core machine: section 16) and still repeat exactly. Each
//! thread keeps its own ChaCha8 generator, seeded by [`seed_dropout`] at the start of a step;
//! the mask is drawn on the host and uploaded as a constant (`0` or `1 / keep`), so it costs one
//! upload and one multiplication on any backend and needs nothing from the backend's generator.
//!
//! Attention and feed-forward blocks use Burn's modules for their weights (the checkpoints'
//! parameter paths stay `…attention.query.weight`, `…ffn.linear_inner.weight`) and run their
//! forward here ([`attend`], [`feed_forward`]) so that this dropout, not Burn's, is applied.

use std::cell::RefCell;

use burn::nn::attention::MultiHeadAttention;
use burn::nn::transformer::PositionWiseFeedForward;
use burn::prelude::*;
use burn::tensor::activation::softmax;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

thread_local! {
    /// This thread's mask generator; seed 0 until [`seed_dropout`] is called.
    static MASKS: RefCell<ChaCha8Rng> = RefCell::new(ChaCha8Rng::seed_from_u64(0));
}

/// Seeds the calling thread's dropout masks: every [`Dropout::forward`] on this thread after it
/// draws from a stream that depends on `seed` alone.
pub fn seed_dropout(seed: u64) {
    MASKS.with(|g| *g.borrow_mut() = ChaCha8Rng::seed_from_u64(seed));
}

/// `count` mask values, each `1 / keep` with probability `keep` and `0` otherwise, from the
/// calling thread's generator.
fn draw_mask(count: usize, keep: f64) -> Vec<f32> {
    // A draw below keep · 2³² keeps the element; exact to 2⁻³² in probability.
    let threshold = (keep * 4_294_967_296.0) as u64;
    let scale = (1.0 / keep) as f32;
    // The words in one `fill` (ChaCha's blocks copied out whole), then compared in a loop that
    // vectorises: the same words in the same order as one `random::<u32>()` per element (test
    // `masks_are_the_per_element_draws`), without a call and a block-index check per element.
    // The masks were about 3.6 % of a `perf` profile of the chair preset's training; the
    // change is not separable from the machine's noise in a step A/B (`docs/performance.md`).
    let mut words = vec![0u32; count];
    MASKS.with(|g| g.borrow_mut().fill(&mut words[..]));
    words
        .into_iter()
        .map(|w| if u64::from(w) < threshold { scale } else { 0.0 })
        .collect()
}

/// Inverted dropout with probability `prob`, active only on an autodiff device (training);
/// the identity elsewhere (validation, evaluation, inference).
#[derive(Module, Debug)]
pub struct Dropout {
    prob: f64,
}

impl Dropout {
    /// A dropout of probability `prob` (checked to be in `[0, 1)` by the model config).
    pub fn new(prob: f64) -> Dropout {
        Dropout { prob }
    }

    /// # Shapes
    /// - input: any → the same
    pub fn forward<const D: usize>(&self, input: Tensor<D>) -> Tensor<D> {
        if self.prob == 0.0 || !input.device().is_autodiff() {
            return input;
        }
        let shape = input.shape();
        let mask = draw_mask(shape.num_elements(), 1.0 - self.prob);
        let mask = Tensor::<D>::from_data(TensorData::new(mask, shape), &input.device());
        input * mask
    }
}

/// Burn's multi-head attention (its weights, its padding mask and its `min_float`, plain
/// softmax) with this module's dropout on the attention weights, where Burn applies its own.
///
/// # Shapes
/// - q: `[B, Q, d]`, keys: `[B, K, d]`, key_pad: `[B, K]` (true = padded) → `[B, Q, d]`
pub fn attend(
    mha: &MultiHeadAttention,
    dropout: &Dropout,
    q: Tensor<3>,
    keys: Tensor<3>,
    key_pad: Tensor<2, Bool>,
) -> Tensor<3> {
    let [b, nq, d] = q.dims();
    let [_, nk, _] = keys.dims();
    let heads = |x: Tensor<3>, linear: &burn::nn::Linear, n: usize| {
        linear
            .forward(x)
            .reshape([b, n, mha.n_heads, mha.d_k])
            .swap_dims(1, 2)
    };
    let query = heads(q, &mha.query, nq);
    let key = heads(keys.clone(), &mha.key, nk);
    let value = heads(keys, &mha.value, nk);
    let scores = query
        .matmul(key.transpose())
        .div_scalar((mha.d_k as f32).sqrt())
        .mask_fill(key_pad.reshape([b, 1, 1, nk]), mha.min_float);
    let weights = dropout.forward(softmax(scores, 3));
    let context = weights.matmul(value).swap_dims(1, 2).reshape([b, nq, d]);
    mha.output.forward(context)
}

/// Burn's position-wise feed-forward block (its weights and activation) with this module's
/// dropout after the activation, where Burn applies its own.
///
/// # Shapes
/// - x: `[B, S, d]` → `[B, S, d]`
pub fn feed_forward(ffn: &PositionWiseFeedForward, dropout: &Dropout, x: Tensor<3>) -> Tensor<3> {
    let h = ffn.activation.forward(ffn.linear_inner.forward(x));
    ffn.linear_outer.forward(dropout.forward(h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::attention::{MhaInput, MultiHeadAttentionConfig};
    use burn::nn::transformer::PositionWiseFeedForwardConfig;
    use burn::tensor::Distribution;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    /// The masks are the stream one `random::<u32>()` per element gives, across calls whose
    /// counts leave ChaCha's blocks part-used.
    #[test]
    fn masks_are_the_per_element_draws() {
        seed_dropout(9);
        let mut reference = ChaCha8Rng::seed_from_u64(9);
        let keep = 0.9;
        let threshold = (keep * 4_294_967_296.0) as u64;
        for count in [1, 7, 64, 65, 0, 1000, 3] {
            let want: Vec<f32> = (0..count)
                .map(|_| {
                    let w = u64::from(reference.random::<u32>());
                    if w < threshold {
                        (1.0 / keep) as f32
                    } else {
                        0.0
                    }
                })
                .collect();
            assert_eq!(draw_mask(count, keep), want, "count {count}");
        }
    }

    /// Without dropout, `attend` is Burn's attention and `feed_forward` Burn's block, to the
    /// last bit (the same ops in the same order), padded keys included.
    #[test]
    fn attention_and_feed_forward_equal_burns_without_dropout() {
        let device = Device::default();
        device.seed(5);
        let mha = MultiHeadAttentionConfig::new(8, 2)
            .with_dropout(0.0)
            .init(&device);
        let q = Tensor::<3>::random([2, 3, 8], Distribution::Default, &device);
        let k = Tensor::<3>::random([2, 4, 8], Distribution::Default, &device);
        let pad = Tensor::<2, Bool>::from_data(
            TensorData::new(
                vec![false, false, true, true, false, false, false, true],
                [2, 4],
            ),
            &device,
        );
        let burns = mha
            .forward(MhaInput::new(q.clone(), k.clone(), k.clone()).mask_pad(pad.clone()))
            .context;
        let ours = attend(&mha, &Dropout::new(0.1), q.clone(), k, pad);
        assert_eq!(values(ours), values(burns));

        let ffn = PositionWiseFeedForwardConfig::new(8, 16)
            .with_dropout(0.0)
            .init(&device);
        assert_eq!(
            values(feed_forward(&ffn, &Dropout::new(0.1), q.clone())),
            values(ffn.forward(q))
        );
    }

    /// On an autodiff device a mask drops about `prob` of the elements, scales the rest by
    /// `1 / keep`, and repeats exactly after the same seed, whatever another thread draws
    /// meanwhile.
    #[test]
    fn masks_drop_prob_scale_the_rest_and_repeat_per_thread_seed() {
        let device = Device::default().autodiff();
        let dropout = Dropout::new(0.25);
        let ones = || Tensor::<2>::ones([200, 500], &device);
        let draw = |seed: u64| {
            seed_dropout(seed);
            values(dropout.forward(ones()))
        };
        let first = draw(7);
        let dropped = first.iter().filter(|&&v| v == 0.0).count() as f64 / first.len() as f64;
        // 100 000 Bernoulli(0.25) draws: std 0.0014, so ±0.01 is 7 standard deviations.
        assert!((dropped - 0.25).abs() < 0.01, "dropped fraction {dropped}");
        assert!(
            first
                .iter()
                .all(|&v| v == 0.0 || (v - 1.0 / 0.75).abs() < 1e-6)
        );
        let other = std::thread::spawn(move || {
            seed_dropout(7);
            let device = Device::default().autodiff();
            (0..5)
                .map(|_| values(Dropout::new(0.25).forward(Tensor::<2>::ones([200, 500], &device))))
                .collect::<Vec<_>>()
        });
        let again = draw(7);
        let other = other.join().unwrap();
        assert_eq!(again, first);
        assert_eq!(
            other[0], first,
            "another thread with the same seed draws the same mask"
        );
        assert_ne!(draw(8), first);
    }

    /// Off the autodiff device (validation, evaluation) dropout is the identity.
    #[test]
    fn dropout_is_the_identity_without_autodiff() {
        let device = Device::default();
        let x = Tensor::<2>::random([10, 10], Distribution::Default, &device);
        assert_eq!(values(Dropout::new(0.5).forward(x.clone())), values(x));
    }
}
