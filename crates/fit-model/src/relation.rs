//! How the slots of one set read another (or themselves) inside an encoder or decoder layer:
//! multi-head attention (FiT, the paper's transformer) or graph message passing (the DGL
//! baseline of Table 2: "we replace self-attention and decoder-encoder attention modules in FiT
//! with GNNs"). Everything around the relation — residuals, norms, feed-forward blocks, the
//! part-aware encoding, pose concatenation and the predictors — is the same for both.

use burn::nn::attention::{MultiHeadAttention, MultiHeadAttentionConfig};
use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;
use serde::{Deserialize, Serialize};

use crate::dropout::{Dropout, attend};

/// Which relation module the layers use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RelationKind {
    /// Multi-head attention (FiT).
    #[default]
    Attention,
    /// Mean-aggregated graph messages (DGL, Zhan et al. 2020).
    Graph,
}

/// The relation modules of one layer slot for `kind`: exactly one of them is built. Two
/// optional fields rather than an enum keep the parameter paths of FiT's checkpoints
/// (`…layers.0.attention.query.weight`): an enum variant would add a segment to them.
pub(crate) fn relation_modules(
    kind: RelationKind,
    d: usize,
    heads: usize,
    device: &Device,
) -> (Option<MultiHeadAttention>, Option<GraphRelation>) {
    match kind {
        RelationKind::Attention => (
            Some(
                // Burn's own dropout stays off: `relate` applies the thread-seeded one
                // (`dropout.rs`) to the attention weights instead.
                MultiHeadAttentionConfig::new(d, heads)
                    .with_dropout(0.0)
                    .init(device),
            ),
            None,
        ),
        RelationKind::Graph => (None, Some(GraphRelation::new(d, device))),
    }
}

/// What each query slot gathers from the real key slots (padded keys never contribute), with
/// whichever relation module the slot has; `dropout` acts on the attention weights (the graph
/// relation has none).
///
/// # Shapes
/// - q: `[B, Q, d]`, keys: `[B, K, d]`, key_pad: `[B, K]` (true = padded) → `[B, Q, d]`
pub(crate) fn relate(
    attention: Option<&MultiHeadAttention>,
    graph: Option<&GraphRelation>,
    dropout: &Dropout,
    q: Tensor<3>,
    keys: Tensor<3>,
    key_pad: Tensor<2, Bool>,
) -> Tensor<3> {
    match (attention, graph) {
        (Some(attn), _) => attend(attn, dropout, q, keys, key_pad),
        (None, Some(graph)) => graph.forward(q, keys, key_pad),
        (None, None) => unreachable!("relation_modules builds one of the two"),
    }
}

/// One round of DGL-style message passing from key nodes to query nodes: the edge message
/// `m_ij = ReLU(A q_i + B k_j)` over every real key `j`, averaged, then projected,
/// `out_i = W · mean_j m_ij`. The layer around it adds the node update (`q_i + out_i`, norm,
/// feed-forward), so stacked layers are DGL's iterations. Fully connected, as DGL's graphs are
/// among the parts of one shape.
#[derive(Module, Debug)]
pub struct GraphRelation {
    message_query: Linear,
    message_key: Linear,
    out: Linear,
    activation: Relu,
}

impl GraphRelation {
    /// A relation of width `d`.
    pub fn new(d: usize, device: &Device) -> GraphRelation {
        GraphRelation {
            message_query: LinearConfig::new(d, d).init(device),
            message_key: LinearConfig::new(d, d).with_bias(false).init(device),
            out: LinearConfig::new(d, d).init(device),
            activation: Relu::new(),
        }
    }

    /// # Shapes
    /// - q: `[B, Q, d]`, keys: `[B, K, d]`, key_pad: `[B, K]` → `[B, Q, d]`
    pub fn forward(&self, q: Tensor<3>, keys: Tensor<3>, key_pad: Tensor<2, Bool>) -> Tensor<3> {
        let [b, nq, d] = q.dims();
        let [_, nk, _] = keys.dims();
        let messages = self.activation.forward(
            self.message_query.forward(q).unsqueeze_dim::<4>(2)
                + self.message_key.forward(keys).unsqueeze_dim::<4>(1),
        ); // [B, Q, K, d]
        let real = key_pad.bool_not().float().reshape([b, 1, nk, 1]);
        let count = real.clone().sum_dim(2).clamp_min(1.0); // [B, 1, 1, 1]
        let mean = ((messages * real).sum_dim(2) / count).reshape([b, nq, d]);
        self.out.forward(mean)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The graph relation against a host loop over the edges, with one key padded.
    #[test]
    fn graph_messages_are_the_mean_over_real_keys_of_the_edge_mlp() {
        let device = Device::default();
        device.seed(3);
        let d = 4;
        let g = GraphRelation::new(d, &device);
        let q = Tensor::<3>::random([1, 2, d], burn::tensor::Distribution::Default, &device);
        let k = Tensor::<3>::random([1, 3, d], burn::tensor::Distribution::Default, &device);
        let pad = Tensor::<2, Bool>::from_data(
            burn::tensor::TensorData::new(vec![false, true, false], [1, 3]),
            &device,
        );
        let got: Vec<f32> = g
            .forward(q.clone(), k.clone(), pad)
            .into_data()
            .try_to_vec()
            .unwrap();
        let host = |t: Tensor<3>| -> Vec<f32> { t.into_data().try_to_vec().unwrap() };
        let (aq, bk) = (
            host(g.message_query.forward(q)),
            host(g.message_key.forward(k)),
        );
        let w: Vec<f32> = g.out.weight.val().into_data().try_to_vec().unwrap(); // [d_in, d_out]
        let bias: Vec<f32> = g
            .out
            .bias
            .as_ref()
            .unwrap()
            .val()
            .into_data()
            .try_to_vec()
            .unwrap();
        for i in 0..2 {
            let mean: Vec<f32> = (0..d)
                .map(|c| {
                    [0, 2]
                        .iter()
                        .map(|&j| (aq[i * d + c] + bk[j * d + c]).max(0.0))
                        .sum::<f32>()
                        / 2.0
                })
                .collect();
            for o in 0..d {
                let want = bias[o] + (0..d).map(|c| mean[c] * w[c * d + o]).sum::<f32>();
                assert!((got[i * d + o] - want).abs() < 1e-5, "{i} {o}");
            }
        }
    }
}
