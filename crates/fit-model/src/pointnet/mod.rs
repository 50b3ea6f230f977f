//! The per-part PointNet (Qi et al. 2017, "vanilla"): a shared per-point MLP, then a max pool
//! over the points, giving one permutation-invariant feature per part. No batch norm, so a
//! padded part can never influence a real one.
//!
//! The max pool passes gradient to one point per feature channel only (its maximum), and the
//! per-point MLP treats every point alone, so the backward pass of a cloud needs only those
//! "critical points" (Qi et al.'s term). When gradients are tracked and a cloud has many more
//! points than features, [`PointNet::forward`] first finds them with a forward pass that
//! records no graph, then runs the recorded pass on those `d` points alone: the same feature,
//! the same gradients up to rounding, a fraction of the backward's work and memory. Without
//! gradients (evaluation, validation, `fit-complete`) the max pool runs over the last layer
//! computed transposed, so it reduces contiguous rows.

mod host;

pub use host::matmul;

use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;
use burn::tensor::module::linear;
use serde::{Deserialize, Serialize};

/// How PointNet's pass with gradients treats the points (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PointNetBackward {
    /// The critical points when a cloud has more than twice as many points as features (the
    /// paper's 1 000 points and 256 features), every point otherwise.
    #[default]
    Auto,
    /// Every point of every cloud through the recorded pass.
    Dense,
    /// Always the critical points (when gradients are tracked).
    Critical,
}

/// PointNet widths, e.g. `[64, 128, 256]` for 3 → 64 → 128 → 256.
#[derive(Debug, Clone)]
pub struct PointNetConfig {
    /// Output width of each per-point layer; the last is the feature size.
    pub widths: Vec<usize>,
    /// Which points the pass with gradients runs on.
    pub backward: PointNetBackward,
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
            backward: self.backward,
            host: true,
        }
    }
}

/// Shared per-point MLP + max pool.
#[derive(Module, Debug)]
pub struct PointNet {
    layers: Vec<Linear>,
    activation: Relu,
    #[module(skip)]
    backward: PointNetBackward,
    /// Whether the pass without a graph runs on the host when the device is flex's
    /// (`host.rs`; on by default, off to compare with the tensor ops).
    #[module(skip)]
    host: bool,
}

impl PointNet {
    /// Feature size.
    pub fn out_dim(&self) -> usize {
        self.layers.last().map_or(3, |l| l.weight.dims()[1])
    }

    /// One feature per part. The per-point layers run as one large matrix product over every
    /// point of every part of the batch (or over each part's critical points, see the module
    /// doc).
    ///
    /// # Shapes
    /// - points: `[B, P, n, 3]`
    /// - output: `[B, P, out_dim]`
    pub fn forward(&self, points: Tensor<4>) -> Tensor<3> {
        let [b, p, n, _] = points.dims();
        let (u, d) = (b * p, self.out_dim());
        let mut clouds = points.reshape([u, n, 3]);
        let on_host = self.host && host::on_flex(&clouds.device());
        if on_host && !self.tracked() {
            return host::pooled(&self.layers, clouds).reshape([b, p, d]);
        }
        if let Some(last) = self.layers.last()
            && !self.tracked()
        {
            // No graph to record: the max pool over the transposed last layer (see
            // `peaks_transposed`), then the bias, which `max` commutes with exactly (rounding
            // is monotonic).
            let pooled = self.peaks_transposed(clouds).max_dim(2).reshape([u, d]);
            let pooled = match &last.bias {
                Some(bias) => pooled + bias.val().unsqueeze_dim::<2>(0),
                None => pooled,
            };
            return pooled.reshape([b, p, d]);
        }
        let mut m = n;
        if self.critical_points(n) {
            let argmax = if on_host {
                host::critical(&self.layers, clouds.clone())
            } else {
                self.peaks_transposed(clouds.clone().detach()).argmax(2)
            };
            clouds = clouds.gather(1, argmax.repeat_dim(2, 3));
            m = d;
        }
        self.mlp(clouds.reshape([u * m, 3]))
            .reshape([u, m, d])
            .max_dim(1)
            .reshape([b, p, d])
    }

    /// This PointNet with the host pass (`host.rs`) on or off; the features and critical
    /// points are the same either way.
    pub fn with_host_pass(mut self, on: bool) -> Self {
        self.host = on;
        self
    }

    /// Whether the parameters track gradients (a training forward).
    fn tracked(&self) -> bool {
        self.layers
            .last()
            .is_some_and(|last| last.weight.val().is_require_grad())
    }

    /// Whether a pass over clouds of `n` points runs on the critical points: gradients are
    /// tracked and the mode asks for it.
    pub fn critical_points(&self, n: usize) -> bool {
        let tracked = self.tracked();
        match self.backward {
            PointNetBackward::Dense => false,
            PointNetBackward::Critical => tracked,
            PointNetBackward::Auto => tracked && n > 2 * self.out_dim(),
        }
    }

    /// Each cloud's last-layer activations before the bias, computed transposed (one `[d, n]`
    /// matrix per cloud) and without recording the graph: the critical points' argmax and the
    /// untracked max pool then run along contiguous rows, flex's SIMD path. Along the point
    /// axis of `[U, n, d]` flex takes a scalar strided loop, which was 15 % of a paper-sized
    /// evaluation (perf, `fit-train --bench-eval`). The bias is left out: a constant per
    /// channel moves no maximum.
    ///
    /// # Shapes
    /// - clouds: `[U, n, 3]` → `[U, d, n]`
    fn peaks_transposed(&self, clouds: Tensor<3>) -> Tensor<3> {
        let [u, n, _] = clouds.dims();
        let (hidden, last) = self.layers.split_at(self.layers.len() - 1);
        let mut x = clouds.reshape([u * n, 3]);
        for layer in hidden {
            let bias = layer.bias.as_ref().map(|b| b.val().detach());
            x = self
                .activation
                .forward(linear(x, layer.weight.val().detach(), bias));
        }
        let c = x.dims()[1];
        let w = last[0]
            .weight
            .val()
            .detach()
            .transpose()
            .unsqueeze_dim::<3>(0);
        w.matmul(x.reshape([u, n, c]).swap_dims(1, 2))
    }

    /// The shared per-point MLP.
    ///
    /// # Shapes
    /// - x: `[N, 3]` → `[N, out_dim]`
    fn mlp(&self, mut x: Tensor<2>) -> Tensor<2> {
        let last = self.layers.len().saturating_sub(1);
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if i < last {
                x = self.activation.forward(x);
            }
        }
        x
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A batch of `u` clouds of `n` points, deterministic and spread over the unit cube.
    fn clouds(u: usize, n: usize, device: &Device) -> Tensor<4> {
        let values: Vec<f32> = (0..u * n * 3)
            .map(|i| ((i as f32 * 0.618_034).fract() - 0.5) * 2.0)
            .collect();
        crate::input::float(&values, [1, u, n, 3], device)
    }

    fn net(backward: PointNetBackward, device: &Device) -> PointNet {
        PointNetConfig {
            widths: vec![16, 24, 8],
            backward,
        }
        .init(device)
    }

    /// The features of `x` and the gradients of the layers' weights under a loss that weights
    /// every feature differently (so each channel's maximum matters).
    fn features_and_gradients(net: &PointNet, x: Tensor<4>) -> (Vec<f32>, Vec<f32>) {
        let device = x.device();
        let features = net.forward(x);
        let [b, p, d] = features.dims();
        let w: Vec<f32> = (0..b * p * d).map(|i| (i as f32 * 0.37).sin()).collect();
        let loss = (features.clone() * crate::input::float(&w, [b, p, d], &device)).sum();
        let grads = loss.backward();
        let mut g: Vec<f32> = Vec::new();
        for layer in &net.layers {
            let gw = layer.weight.grad(&grads).expect("weight gradient");
            g.extend(gw.into_data().iter::<f32>());
        }
        (features.into_data().iter::<f32>().collect(), g)
    }

    /// The critical-point pass gives the dense pass's features and weight gradients.
    #[test]
    fn critical_points_give_the_dense_features_and_gradients() {
        let device = Device::default().autodiff();
        let base = net(PointNetBackward::Dense, &device);
        let run = |backward| {
            let mut net = base.clone();
            net.backward = backward;
            let x = clouds(5, 100, &device);
            assert_eq!(
                net.critical_points(100),
                backward == PointNetBackward::Critical
            );
            features_and_gradients(&net, x)
        };
        let (fd, gd) = run(PointNetBackward::Dense);
        let (fc, gc) = run(PointNetBackward::Critical);
        assert_eq!(fd.len(), fc.len());
        for (a, b) in fd.iter().zip(&fc) {
            assert!((a - b).abs() < 1e-6, "feature {a} vs {b}");
        }
        assert_eq!(gd.len(), gc.len());
        assert!(
            gd.iter().any(|g| g.abs() > 1e-3),
            "the loss reaches the weights"
        );
        for (a, b) in gd.iter().zip(&gc) {
            assert!(
                (a - b).abs() < 1e-4 * (1.0 + a.abs()),
                "gradient {a} vs {b}"
            );
        }
    }

    /// `auto` takes the critical points only for clouds of more than twice the feature width,
    /// and never without gradients.
    #[test]
    fn auto_takes_critical_points_for_large_tracked_clouds_only() {
        let tracked = net(PointNetBackward::Auto, &Device::default().autodiff());
        assert!(!tracked.critical_points(16));
        assert!(tracked.critical_points(17));
        let plain = net(PointNetBackward::Auto, &Device::default());
        assert!(!plain.critical_points(1000));
        let forced = net(PointNetBackward::Critical, &Device::default());
        assert!(!forced.critical_points(1000));
    }

    /// Without gradients the pool runs over the transposed last layer: the same features as
    /// the per-point MLP followed by the max over the points (and a bias that matters: the
    /// comparison fails if it is dropped).
    #[test]
    fn untracked_pool_equals_the_pool_over_the_point_axis() {
        let device = Device::default();
        let net = net(PointNetBackward::Auto, &device);
        let (u, n) = (6, 70);
        let x = clouds(u, n, &device);
        let fast: Vec<f32> = net.forward(x.clone()).into_data().iter::<f32>().collect();
        let plain: Vec<f32> = net
            .mlp(x.reshape([u * n, 3]))
            .reshape([u, n, 8])
            .max_dim(1)
            .into_data()
            .iter::<f32>()
            .collect();
        assert_eq!(fast.len(), u * 8);
        for (a, b) in fast.iter().zip(&plain) {
            assert!((a - b).abs() < 1e-6, "feature {a} vs {b}");
        }
        let bias: Vec<f32> = net.layers[2]
            .bias
            .as_ref()
            .unwrap()
            .val()
            .into_data()
            .iter::<f32>()
            .collect();
        assert!(bias.iter().any(|b| b.abs() > 1e-3), "the bias is not zero");
    }

    /// The paper's widths (64, 128, 256), so that every layer's products have the sizes the
    /// host pass meets in use.
    fn paper_net(backward: PointNetBackward, device: &Device) -> PointNet {
        PointNetConfig {
            widths: vec![64, 128, 256],
            backward,
        }
        .init(device)
    }

    fn bits(t: Tensor<3>) -> Vec<u32> {
        t.into_data().iter::<f32>().map(f32::to_bits).collect()
    }

    /// The host pass (flex) gives the tensor ops' features bit for bit, over clouds that take
    /// several tiles and a partial one.
    #[test]
    fn host_pass_equals_the_tensor_ops_bit_for_bit() {
        let device = Device::default();
        // The pass under test is the one taken (flex is the default device without a GPU).
        #[cfg(not(feature = "cube"))]
        assert!(host::on_flex(&device));
        let net = paper_net(PointNetBackward::Auto, &device);
        let x = clouds(5, 2 * host::TILE + 44, &device);
        let fast = bits(net.clone().forward(x.clone()));
        let plain = bits(net.with_host_pass(false).forward(x));
        assert_eq!(fast.len(), 5 * 256);
        assert_eq!(fast, plain);
    }

    /// With gradients, the critical points found on the host are the tensor ops' argmax: the
    /// same features and the same weight gradients, bit for bit.
    #[test]
    fn host_critical_points_give_the_tensor_ops_features_and_gradients() {
        let device = Device::default().autodiff();
        let base = paper_net(PointNetBackward::Critical, &device);
        let run = |host: bool| {
            let net = base.clone().with_host_pass(host);
            let (f, g) = features_and_gradients(&net, clouds(3, 600, &device));
            let bits = |v: Vec<f32>| -> Vec<u32> { v.into_iter().map(f32::to_bits).collect() };
            (bits(f), bits(g))
        };
        let (features, grads) = run(true);
        assert!(grads.iter().any(|&g| f32::from_bits(g).abs() > 1e-3));
        assert_eq!((features, grads), run(false));
    }
}
