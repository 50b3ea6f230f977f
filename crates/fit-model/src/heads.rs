//! The two predictors: 3-layer feed-forward networks (two hidden layers of `hidden` width with
//! ReLU, then a linear projection) giving a classification logit and a 7-d pose per candidate.

use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;

/// A 3-layer MLP.
#[derive(Module, Debug)]
pub struct Mlp3 {
    l1: Linear,
    l2: Linear,
    l3: Linear,
    activation: Relu,
}

impl Mlp3 {
    /// `input → hidden → hidden → output`.
    pub fn new(input: usize, hidden: usize, output: usize, device: &Device) -> Mlp3 {
        Mlp3 {
            l1: LinearConfig::new(input, hidden).init(device),
            l2: LinearConfig::new(hidden, hidden).init(device),
            l3: LinearConfig::new(hidden, output).init(device),
            activation: Relu::new(),
        }
    }

    /// As [`Mlp3::new`] with the output layer at zero: an untrained head outputs 0 (a
    /// refinement that starts as "no change").
    pub fn zero_output(input: usize, hidden: usize, output: usize, device: &Device) -> Mlp3 {
        let mut mlp = Mlp3::new(input, hidden, output, device);
        mlp.l3.weight = burn::module::Param::from_tensor(Tensor::zeros([hidden, output], device));
        mlp.l3.bias = Some(burn::module::Param::from_tensor(Tensor::zeros(
            [output],
            device,
        )));
        mlp
    }

    /// # Shapes
    /// - x: `[B, C, input]` → `[B, C, output]`
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let x = self.activation.forward(self.l1.forward(x));
        let x = self.activation.forward(self.l2.forward(x));
        self.l3.forward(x)
    }
}

/// Turns the pose head's raw output into `[t ; unit q]`. The raw quaternion is offset by the
/// identity `[1, 0, 0, 0]`, so an untrained head starts near "no rotation" rather than near the
/// undefined zero quaternion.
///
/// # Shapes
/// - raw: `[B, C, 7]` → `[B, C, 7]`
pub fn pose_from_raw(raw: Tensor<3>) -> Tensor<3> {
    let [b, c, _] = raw.dims();
    let t = raw.clone().slice([0..b, 0..c, 0..3]);
    let q = raw.slice([0..b, 0..c, 3..7]);
    let identity = Tensor::<3>::from_floats([[[1.0f32, 0.0, 0.0, 0.0]]], &q.device());
    let q = crate::geometry::normalize_quaternion(q + identity);
    Tensor::cat(vec![t, q], 2)
}
