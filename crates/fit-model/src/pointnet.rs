//! The per-part PointNet (Qi et al. 2017, "vanilla"): a shared per-point MLP, then a max pool
//! over the points, giving one permutation-invariant feature per part. No batch norm, so a
//! padded part can never influence a real one.

use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;

/// PointNet widths, e.g. `[64, 128, 256]` for 3 → 64 → 128 → 256.
#[derive(Debug, Clone)]
pub struct PointNetConfig {
    /// Output width of each per-point layer; the last is the feature size.
    pub widths: Vec<usize>,
}

impl PointNetConfig {
    /// Builds the module.
    pub fn init(&self, device: &Device) -> PointNet {
        let mut input = 3;
        let layers = self
            .widths
            .iter()
            .map(|&w| {
                let l = LinearConfig::new(input, w).init(device);
                input = w;
                l
            })
            .collect();
        PointNet {
            layers,
            activation: Relu::new(),
        }
    }
}

/// Shared per-point MLP + max pool.
#[derive(Module, Debug)]
pub struct PointNet {
    layers: Vec<Linear>,
    activation: Relu,
}

impl PointNet {
    /// Feature size.
    pub fn out_dim(&self) -> usize {
        self.layers.last().map_or(3, |l| l.weight.dims()[1])
    }

    /// One feature per part. The per-point layers run as one large matrix product over every
    /// point of every part of the batch.
    ///
    /// # Shapes
    /// - points: `[B, P, n, 3]`
    /// - output: `[B, P, out_dim]`
    pub fn forward(&self, points: Tensor<4>) -> Tensor<3> {
        let [b, p, n, _] = points.dims();
        let mut x = points.reshape([b * p * n, 3]);
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = self.activation.forward(x);
            }
        }
        let d = self.out_dim();
        x.reshape([b * p, n, d]).max_dim(1).reshape([b, p, d])
    }

    /// One feature per cloud of a stack of clouds (the distinct clouds of a batch, see
    /// [`crate::FitInput`]).
    ///
    /// # Shapes
    /// - clouds: `[U, n, 3]` → `[U, out_dim]`
    pub fn forward_clouds(&self, clouds: Tensor<3>) -> Tensor<2> {
        let [u, _, _] = clouds.dims();
        self.forward(clouds.unsqueeze_dim::<4>(0))
            .reshape([u, self.out_dim()])
    }
}

/// The rows of per-cloud features that each slot of a batch holds.
///
/// # Shapes
/// - features: `[U, d]`, index: `[B·S]` → `[B, S, d]`
pub fn per_slot(features: &Tensor<2>, index: Tensor<1, Int>, b: usize, s: usize) -> Tensor<3> {
    let [_, d] = features.dims();
    features.clone().select(0, index).reshape([b, s, d])
}
