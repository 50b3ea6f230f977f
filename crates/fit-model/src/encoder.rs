//! The encoder: self-attention (or, for the DGL baseline, graph messages; `relation.rs`) over
//! the given parts. With pose concatenation on, each layer's
//! input is `[feature ; pose]` (7 more channels) projected back to the model width, and the
//! memory handed to the decoder is `[encoder output ; pose]` projected likewise.

use burn::nn::attention::MultiHeadAttention;
use burn::nn::transformer::{PositionWiseFeedForward, PositionWiseFeedForwardConfig};
use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig, Relu};
use burn::prelude::*;

use crate::dropout::{Dropout, feed_forward};
use crate::relation::{GraphRelation, RelationKind, relate, relation_modules};

/// Shape of one encoder or decoder layer.
#[derive(Debug, Clone, Copy)]
pub struct LayerShape {
    /// Model width.
    pub d_model: usize,
    /// Attention heads.
    pub heads: usize,
    /// Feed-forward width.
    pub d_ff: usize,
    /// Dropout probability.
    pub dropout: f64,
    /// Pre-norm layers (`x + f(norm(x))`, a final norm after the stack) instead of the
    /// original transformer's post-norm (`norm(x + f(x))`).
    pub norm_first: bool,
    /// Width of the pose MLP that embeds the poses before they are concatenated; 0 for the raw
    /// 7-d `[t, q]`.
    pub pose_mlp: usize,
    /// Fourier octaves of the translation fed to the pose MLP (see [`PoseMlp`]).
    pub pose_frequencies: usize,
    /// Attention (FiT) or graph messages (the DGL baseline) between slots.
    pub relation: RelationKind,
}

impl LayerShape {
    /// The relation modules of one layer slot (one of the two is built).
    pub(crate) fn relation(
        &self,
        device: &Device,
    ) -> (Option<MultiHeadAttention>, Option<GraphRelation>) {
        relation_modules(self.relation, self.d_model, self.heads, device)
    }
    pub(crate) fn norm(&self, device: &Device) -> LayerNorm {
        LayerNormConfig::new(self.d_model).init(device)
    }
    pub(crate) fn ffn(&self, device: &Device) -> PositionWiseFeedForward {
        // Burn's own dropout stays off: `feed_forward` applies the thread-seeded one.
        PositionWiseFeedForwardConfig::new(self.d_model, self.d_ff)
            .with_dropout(0.0)
            .init(device)
    }
    pub(crate) fn dropout(&self) -> Dropout {
        Dropout::new(self.dropout)
    }
    /// Width of the pose as concatenated: 7 for the raw `[t, q]`, else the pose MLP's.
    pub(crate) fn pose_dim(&self) -> usize {
        if self.pose_mlp > 0 { self.pose_mlp } else { 7 }
    }

    pub(crate) fn pose_projection(&self, device: &Device) -> Linear {
        LinearConfig::new(self.d_model + self.pose_dim(), self.d_model).init(device)
    }

    /// The final norm of a pre-norm stack (`None` for post-norm).
    pub(crate) fn final_norm(&self, device: &Device) -> Option<LayerNorm> {
        self.norm_first.then(|| self.norm(device))
    }
}

/// A residual sub-layer in either norm placement: `x + f(norm(x))` (pre-norm) or
/// `norm(x + f(x))` (post-norm); `f` includes the dropout.
pub(crate) fn residual(
    norm_first: bool,
    norm: &LayerNorm,
    x: Tensor<3>,
    f: impl FnOnce(Tensor<3>) -> Tensor<3>,
) -> Tensor<3> {
    if norm_first {
        x.clone() + f(norm.forward(x))
    } else {
        norm.forward(x.clone() + f(x))
    }
}

/// Embeds a 7-d pose `[t, q]` with a 2-layer MLP (→ width → width, ReLU between): a sharper
/// pose signal than the raw 7 numbers among hundreds of feature channels. With `frequencies`
/// F > 0 the translation enters as Fourier features too, `[t, sin(2^f π t), cos(2^f π t)]`
/// for f < F, so that dot products in attention can compare positions (a kernel of their
/// difference) instead of only scaling them.
#[derive(Module, Debug)]
pub struct PoseMlp {
    l1: Linear,
    l2: Linear,
    activation: Relu,
    frequencies: usize,
}

impl PoseMlp {
    /// A pose MLP of `width` output channels over `frequencies` Fourier octaves of t.
    pub fn new(width: usize, frequencies: usize, device: &Device) -> PoseMlp {
        PoseMlp {
            l1: LinearConfig::new(7 + 6 * frequencies, width).init(device),
            l2: LinearConfig::new(width, width).init(device),
            activation: Relu::new(),
            frequencies,
        }
    }

    /// # Shapes
    /// - pose: `[B, S, 7]` → `[B, S, width]`
    pub fn forward(&self, pose: Tensor<3>) -> Tensor<3> {
        let x = if self.frequencies == 0 {
            pose
        } else {
            let [b, s, _] = pose.dims();
            let t = pose.clone().slice([0..b, 0..s, 0..3]);
            let mut parts = vec![pose];
            for f in 0..self.frequencies {
                let scaled = t
                    .clone()
                    .mul_scalar(std::f64::consts::PI * (1u64 << f) as f64);
                parts.push(scaled.clone().sin());
                parts.push(scaled.cos());
            }
            Tensor::cat(parts, 2)
        };
        self.l2.forward(self.activation.forward(self.l1.forward(x)))
    }
}

/// Concatenates poses to features and projects back to the model width.
///
/// # Shapes
/// - x: `[B, S, d]`, pose: `[B, S, 7]` → `[B, S, d]`
pub(crate) fn with_pose(proj: &Linear, x: Tensor<3>, pose: Tensor<3>) -> Tensor<3> {
    proj.forward(Tensor::cat(vec![x, pose], 2))
}

/// One self-attention (or graph) layer, optionally pose-aware.
#[derive(Module, Debug)]
pub struct EncoderLayer {
    pose_in: Option<Linear>,
    attention: Option<MultiHeadAttention>,
    graph: Option<GraphRelation>,
    norm_attention: LayerNorm,
    ffn: PositionWiseFeedForward,
    norm_ffn: LayerNorm,
    dropout: Dropout,
    norm_first: bool,
}

impl EncoderLayer {
    /// Builds a layer; `pose_aware` adds the pose projection at its input.
    pub fn new(shape: &LayerShape, pose_aware: bool, device: &Device) -> EncoderLayer {
        let (attention, graph) = shape.relation(device);
        EncoderLayer {
            pose_in: pose_aware.then(|| shape.pose_projection(device)),
            attention,
            graph,
            norm_attention: shape.norm(device),
            ffn: shape.ffn(device),
            norm_ffn: shape.norm(device),
            dropout: shape.dropout(),
            norm_first: shape.norm_first,
        }
    }

    /// # Shapes
    /// - x: `[B, G, d]`, pose: `[B, G, 7]`, pad: `[B, G]` (true = padded) → `[B, G, d]`
    pub fn forward(&self, x: Tensor<3>, pose: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<3> {
        let x = match &self.pose_in {
            Some(proj) => with_pose(proj, x, pose),
            None => x,
        };
        let x = residual(self.norm_first, &self.norm_attention, x, |h| {
            let a = relate(
                self.attention.as_ref(),
                self.graph.as_ref(),
                &self.dropout,
                h.clone(),
                h,
                pad,
            );
            self.dropout.forward(a)
        });
        residual(self.norm_first, &self.norm_ffn, x, |h| {
            self.dropout
                .forward(feed_forward(&self.ffn, &self.dropout, h))
        })
    }
}

/// The encoder: layers, then the (optionally pose-aware) memory.
#[derive(Module, Debug)]
pub struct Encoder {
    layers: Vec<EncoderLayer>,
    memory_pose: Option<Linear>,
    pose_mlp: Option<PoseMlp>,
    final_norm: Option<LayerNorm>,
}

/// Where an encoder concatenates the given parts' poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoseInputs {
    /// At the input of every layer.
    pub layers: bool,
    /// To the memory.
    pub memory: bool,
}

impl Encoder {
    /// Builds `layers` layers.
    /// Builds `layers` layers; with `shape.pose_mlp > 0` the poses go through a [`PoseMlp`]
    /// of that width first.
    pub fn new(shape: &LayerShape, layers: usize, poses: PoseInputs, device: &Device) -> Encoder {
        let any = poses.layers || poses.memory;
        Encoder {
            layers: (0..layers)
                .map(|_| EncoderLayer::new(shape, poses.layers, device))
                .collect(),
            memory_pose: poses.memory.then(|| shape.pose_projection(device)),
            pose_mlp: (any && shape.pose_mlp > 0)
                .then(|| PoseMlp::new(shape.pose_mlp, shape.pose_frequencies, device)),
            final_norm: shape.final_norm(device),
        }
    }

    /// The memory bank of the incomplete assembly.
    ///
    /// # Shapes
    /// - x: `[B, G, d]`, pose: `[B, G, 7]`, pad: `[B, G]` → `[B, G, d]`
    pub fn forward(&self, x: Tensor<3>, pose: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<3> {
        let pose = match &self.pose_mlp {
            Some(mlp) => mlp.forward(pose),
            None => pose,
        };
        let mut x = x;
        for layer in &self.layers {
            x = layer.forward(x, pose.clone(), pad.clone());
        }
        if let Some(norm) = &self.final_norm {
            x = norm.forward(x);
        }
        match &self.memory_pose {
            Some(proj) => with_pose(proj, x, pose),
            None => x,
        }
    }
}
