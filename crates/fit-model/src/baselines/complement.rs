//! The Complement baseline (after Sung et al. 2017, "ComplementMe"): the incomplete shape and
//! each candidate (its PointNet feature and, as FiT's candidates, its part-aware encoding) are
//! embedded in one space, and a candidate's score is the (scaled) cosine
//! similarity of the two embeddings. Trained with L_c, that is a binary contrastive objective:
//! the matched missing parts are the positives, the rest of the toolkit the negatives. A
//! placement head predicts the pose from the shape and candidate features.
//!
//! Left out of the original: its mixture-density retrieval over the embedding space (one
//! similarity instead), and its iterative part-by-part synthesis (the toolkit is given here).

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;

use super::{candidate_features, position_encoding, shape_feature, with_shape};
use crate::FitInput;
use crate::fit::{FitConfig, FitOutput};
use crate::heads::{Mlp3, pose_from_raw};
use crate::pointnet::{PointNet, PointNetConfig};
use crate::position::PartPositionEncoding;

/// Logit of a cosine similarity of 1 (a temperature of 0.1).
pub const SIMILARITY_SCALE: f32 = 10.0;

/// Two PointNets, two embedding projections, a placement head.
#[derive(Module, Debug)]
pub struct Complement {
    shape_net: PointNet,
    part_net: PointNet,
    shape_embedding: Linear,
    part_embedding: Linear,
    pose_head: Mlp3,
    position: Option<PartPositionEncoding>,
}

fn unit(x: Tensor<3>) -> Tensor<3> {
    let norm = x.clone().square().sum_dim(2).sqrt().clamp_min(1e-6);
    x / norm
}

impl Complement {
    /// Builds the model: PointNets of `cfg.pointnet`, embeddings and head of `cfg.head_hidden`.
    pub fn new(cfg: &FitConfig, device: &Device) -> Complement {
        let net = || {
            PointNetConfig {
                widths: cfg.pointnet.clone(),
                backward: cfg.pointnet_backward,
            }
            .init(device)
        };
        let (shape_net, part_net) = (net(), net());
        let (ds, dp) = (
            shape_net.out_dim(),
            part_net.out_dim() + 2 * cfg.position_dim,
        );
        Complement {
            position: position_encoding(cfg, device),
            shape_embedding: LinearConfig::new(ds, cfg.head_hidden).init(device),
            part_embedding: LinearConfig::new(dp, cfg.head_hidden).init(device),
            pose_head: Mlp3::new(ds + dp, cfg.head_hidden, 7, device),
            shape_net,
            part_net,
        }
    }

    /// # Shapes
    /// - input: see [`FitInput`] → logits `[B, C]`, poses `[B, C, 7]`, memory `[B, 1, d]` (the
    ///   shape feature)
    pub fn forward(&self, input: &FitInput) -> FitOutput {
        let [b, c] = input.cand_pad.dims();
        let shape = shape_feature(&self.shape_net, input);
        let cands = candidate_features(&self.part_net, self.position.as_ref(), input);
        let es = unit(
            self.shape_embedding
                .forward(shape.clone().unsqueeze_dim::<3>(1)),
        ); // [B, 1, e]
        let ec = unit(self.part_embedding.forward(cands.clone())); // [B, C, e]
        let logits = (ec * es)
            .sum_dim(2)
            .reshape([b, c])
            .mul_scalar(SIMILARITY_SCALE);
        let poses = pose_from_raw(self.pose_head.forward(with_shape(shape.clone(), cands)));
        FitOutput {
            logits,
            poses,
            memory: shape.unsqueeze_dim::<3>(1),
        }
    }
}
