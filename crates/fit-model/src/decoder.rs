//! The decoder: candidates as queries; self-attention among the candidates (switchable), then
//! cross-attention to the memory of the given parts, then a feed-forward block (post-norm).
//! The DGL baseline has graph messages in place of both attentions (`relation.rs`).

use burn::nn::LayerNorm;
use burn::nn::attention::MultiHeadAttention;
use burn::nn::transformer::PositionWiseFeedForward;
use burn::prelude::*;

use crate::dropout::{Dropout, feed_forward};
use crate::encoder::{LayerShape, residual};
use crate::relation::{GraphRelation, relate};

/// One decoder layer.
#[derive(Module, Debug)]
pub struct DecoderLayer {
    self_attention: Option<MultiHeadAttention>,
    self_graph: Option<GraphRelation>,
    norm_self: Option<LayerNorm>,
    cross_attention: Option<MultiHeadAttention>,
    cross_graph: Option<GraphRelation>,
    norm_cross: LayerNorm,
    ffn: PositionWiseFeedForward,
    norm_ffn: LayerNorm,
    dropout: Dropout,
    norm_first: bool,
}

impl DecoderLayer {
    /// Builds a layer; `self_attention` switches the candidates' self-attention.
    pub fn new(shape: &LayerShape, self_attention: bool, device: &Device) -> DecoderLayer {
        let (self_attn, self_graph) = match self_attention {
            true => shape.relation(device),
            false => (None, None),
        };
        let (cross_attention, cross_graph) = shape.relation(device);
        DecoderLayer {
            self_attention: self_attn,
            self_graph,
            norm_self: self_attention.then(|| shape.norm(device)),
            cross_attention,
            cross_graph,
            norm_cross: shape.norm(device),
            ffn: shape.ffn(device),
            norm_ffn: shape.norm(device),
            dropout: shape.dropout(),
            norm_first: shape.norm_first,
        }
    }

    /// # Shapes
    /// - q: `[B, C, d]`, q_pad: `[B, C]`, memory: `[B, G, d]`, memory_pad: `[B, G]` → `[B, C, d]`
    pub fn forward(
        &self,
        q: Tensor<3>,
        q_pad: Tensor<2, Bool>,
        memory: Tensor<3>,
        memory_pad: Tensor<2, Bool>,
    ) -> Tensor<3> {
        let q = match &self.norm_self {
            Some(norm) => residual(self.norm_first, norm, q, |h| {
                let a = relate(
                    self.self_attention.as_ref(),
                    self.self_graph.as_ref(),
                    &self.dropout,
                    h.clone(),
                    h,
                    q_pad,
                );
                self.dropout.forward(a)
            }),
            None => q,
        };
        let q = residual(self.norm_first, &self.norm_cross, q, |h| {
            let a = relate(
                self.cross_attention.as_ref(),
                self.cross_graph.as_ref(),
                &self.dropout,
                h,
                memory.clone(),
                memory_pad,
            );
            self.dropout.forward(a)
        });
        residual(self.norm_first, &self.norm_ffn, q, |h| {
            self.dropout
                .forward(feed_forward(&self.ffn, &self.dropout, h))
        })
    }
}

/// The decoder.
#[derive(Module, Debug)]
pub struct Decoder {
    layers: Vec<DecoderLayer>,
    final_norm: Option<LayerNorm>,
}

impl Decoder {
    /// Builds `layers` layers.
    pub fn new(
        shape: &LayerShape,
        layers: usize,
        self_attention: bool,
        device: &Device,
    ) -> Decoder {
        Decoder {
            layers: (0..layers)
                .map(|_| DecoderLayer::new(shape, self_attention, device))
                .collect(),
            final_norm: shape.final_norm(device),
        }
    }

    /// # Shapes
    /// - q: `[B, C, d]`, q_pad: `[B, C]`, memory: `[B, G, d]`, memory_pad: `[B, G]` → `[B, C, d]`
    pub fn forward(
        &self,
        q: Tensor<3>,
        q_pad: Tensor<2, Bool>,
        memory: Tensor<3>,
        memory_pad: Tensor<2, Bool>,
    ) -> Tensor<3> {
        let mut q = q;
        for layer in &self.layers {
            q = layer.forward(q, q_pad.clone(), memory.clone(), memory_pad.clone());
        }
        match &self.final_norm {
            Some(norm) => norm.forward(q),
            None => q,
        }
    }
}
