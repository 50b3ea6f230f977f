//! The encoder: self-attention over the given parts. With pose concatenation on, each layer's
//! input is `[feature ; pose]` (7 more channels) projected back to the model width, and the
//! memory handed to the decoder is `[encoder output ; pose]` projected likewise.

use burn::nn::attention::{MhaInput, MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::transformer::{PositionWiseFeedForward, PositionWiseFeedForwardConfig};
use burn::nn::{Dropout, DropoutConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;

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
}

impl LayerShape {
    pub(crate) fn attention(&self, device: &Device) -> MultiHeadAttention {
        MultiHeadAttentionConfig::new(self.d_model, self.heads)
            .with_dropout(self.dropout)
            .init(device)
    }
    pub(crate) fn norm(&self, device: &Device) -> LayerNorm {
        LayerNormConfig::new(self.d_model).init(device)
    }
    pub(crate) fn ffn(&self, device: &Device) -> PositionWiseFeedForward {
        PositionWiseFeedForwardConfig::new(self.d_model, self.d_ff)
            .with_dropout(self.dropout)
            .init(device)
    }
    pub(crate) fn dropout(&self) -> Dropout {
        DropoutConfig::new(self.dropout).init()
    }
    pub(crate) fn pose_projection(&self, device: &Device) -> Linear {
        LinearConfig::new(self.d_model + 7, self.d_model).init(device)
    }
}

/// Concatenates poses to features and projects back to the model width.
///
/// # Shapes
/// - x: `[B, S, d]`, pose: `[B, S, 7]` → `[B, S, d]`
pub(crate) fn with_pose(proj: &Linear, x: Tensor<3>, pose: Tensor<3>) -> Tensor<3> {
    proj.forward(Tensor::cat(vec![x, pose], 2))
}

/// One post-norm self-attention layer, optionally pose-aware.
#[derive(Module, Debug)]
pub struct EncoderLayer {
    pose_in: Option<Linear>,
    attention: MultiHeadAttention,
    norm_attention: LayerNorm,
    ffn: PositionWiseFeedForward,
    norm_ffn: LayerNorm,
    dropout: Dropout,
}

impl EncoderLayer {
    /// Builds a layer; `pose_aware` adds the pose projection at its input.
    pub fn new(shape: &LayerShape, pose_aware: bool, device: &Device) -> EncoderLayer {
        EncoderLayer {
            pose_in: pose_aware.then(|| shape.pose_projection(device)),
            attention: shape.attention(device),
            norm_attention: shape.norm(device),
            ffn: shape.ffn(device),
            norm_ffn: shape.norm(device),
            dropout: shape.dropout(),
        }
    }

    /// # Shapes
    /// - x: `[B, G, d]`, pose: `[B, G, 7]`, pad: `[B, G]` (true = padded) → `[B, G, d]`
    pub fn forward(&self, x: Tensor<3>, pose: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<3> {
        let x = match &self.pose_in {
            Some(proj) => with_pose(proj, x, pose),
            None => x,
        };
        let a = self
            .attention
            .forward(MhaInput::self_attn(x.clone()).mask_pad(pad))
            .context;
        let x = self.norm_attention.forward(x + self.dropout.forward(a));
        let f = self.ffn.forward(x.clone());
        self.norm_ffn.forward(x + self.dropout.forward(f))
    }
}

/// The encoder: layers, then the (optionally pose-aware) memory.
#[derive(Module, Debug)]
pub struct Encoder {
    layers: Vec<EncoderLayer>,
    memory_pose: Option<Linear>,
}

impl Encoder {
    /// Builds `layers` layers.
    pub fn new(
        shape: &LayerShape,
        layers: usize,
        pose_in_layers: bool,
        pose_in_memory: bool,
        device: &Device,
    ) -> Encoder {
        Encoder {
            layers: (0..layers)
                .map(|_| EncoderLayer::new(shape, pose_in_layers, device))
                .collect(),
            memory_pose: pose_in_memory.then(|| shape.pose_projection(device)),
        }
    }

    /// The memory bank of the incomplete assembly.
    ///
    /// # Shapes
    /// - x: `[B, G, d]`, pose: `[B, G, 7]`, pad: `[B, G]` → `[B, G, d]`
    pub fn forward(&self, x: Tensor<3>, pose: Tensor<3>, pad: Tensor<2, Bool>) -> Tensor<3> {
        let mut x = x;
        for layer in &self.layers {
            x = layer.forward(x, pose.clone(), pad.clone());
        }
        match &self.memory_pose {
            Some(proj) => with_pose(proj, x, pose),
            None => x,
        }
    }
}
