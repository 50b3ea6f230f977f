//! The global-feature baseline (the paper's "Single Image" row, on point clouds): the
//! incomplete shape is one PointNet feature, each candidate another (with the candidate's
//! part-aware encoding, as FiT's candidates carry it); their concatenation goes through MLP
//! heads for the score and the pose. Nothing relates the parts to one another.

use burn::prelude::*;

use super::{candidate_features, position_encoding, shape_feature, with_shape};
use crate::FitInput;
use crate::fit::{FitConfig, FitOutput};
use crate::heads::{Mlp3, pose_from_raw};
use crate::pointnet::{PointNet, PointNetConfig};
use crate::position::PartPositionEncoding;

/// Shape PointNet, part PointNet, two MLP heads.
#[derive(Module, Debug)]
pub struct GlobalFeature {
    shape_net: PointNet,
    part_net: PointNet,
    score_head: Mlp3,
    pose_head: Mlp3,
    position: Option<PartPositionEncoding>,
}

impl GlobalFeature {
    /// Builds the model: both PointNets of `cfg.pointnet`, heads of `cfg.head_hidden`.
    pub fn new(cfg: &FitConfig, device: &Device) -> GlobalFeature {
        let net = || {
            PointNetConfig {
                widths: cfg.pointnet.clone(),
                backward: cfg.pointnet_backward,
            }
            .init(device)
        };
        let (shape_net, part_net) = (net(), net());
        let d = shape_net.out_dim() + part_net.out_dim() + 2 * cfg.position_dim;
        GlobalFeature {
            position: position_encoding(cfg, device),
            shape_net,
            part_net,
            score_head: Mlp3::new(d, cfg.head_hidden, 1, device),
            pose_head: Mlp3::new(d, cfg.head_hidden, 7, device),
        }
    }

    /// # Shapes
    /// - input: see [`FitInput`] → logits `[B, C]`, poses `[B, C, 7]`, memory `[B, 1, d]` (the
    ///   shape feature)
    pub fn forward(&self, input: &FitInput) -> FitOutput {
        let [b, c] = input.cand_pad.dims();
        let shape = shape_feature(&self.shape_net, input);
        let cands = candidate_features(&self.part_net, self.position.as_ref(), input);
        let x = with_shape(shape.clone(), cands);
        let logits = self.score_head.forward(x.clone()).reshape([b, c]);
        FitOutput {
            logits,
            poses: pose_from_raw(self.pose_head.forward(x)),
            memory: shape.unsqueeze_dim::<3>(1),
        }
    }
}
