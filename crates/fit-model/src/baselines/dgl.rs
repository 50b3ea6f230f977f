//! The DGL-style baseline (after Zhan et al. 2020, "Generative 3D Part Assembly via Dynamic
//! Graph Learning"), adapted to select candidates: one graph over the given parts and the
//! candidates, fully connected among the real nodes. Every iteration passes messages
//! `m_ij = ReLU(A h_i + B h_j)`, averages them over `j`, updates each node
//! `h_i ← h_i + ReLU(W [h_i ; mean_j m_ij])`, and re-predicts each candidate's pose, which the
//! next iteration reads back (pose refinement). Given parts enter with their known poses. The
//! score head reads the candidates' final nodes.
//!
//! Left out of the original: its dynamic relation re-weighting between iterations, the
//! part-instance noise of its generative setting, and its instance encoding of identical parts
//! (the part-aware encoding is FiT's contribution and stays FiT's).

use burn::nn::{Linear, LinearConfig, Relu};
use burn::prelude::*;

use crate::FitInput;
use crate::fit::{FitConfig, FitOutput};
use crate::heads::{Mlp3, pose_from_raw};
use crate::pointnet::{PointNet, PointNetConfig, per_slot};

/// One message-passing iteration with its pose predictor.
#[derive(Module, Debug)]
pub struct GraphStep {
    pose_in: Linear,
    message_self: Linear,
    message_other: Linear,
    update: Linear,
    pose_out: Mlp3,
    activation: Relu,
}

impl GraphStep {
    fn new(d: usize, hidden: usize, device: &Device) -> GraphStep {
        GraphStep {
            pose_in: LinearConfig::new(7, d).init(device),
            message_self: LinearConfig::new(d, d).init(device),
            message_other: LinearConfig::new(d, d).init(device),
            update: LinearConfig::new(2 * d, d).init(device),
            pose_out: Mlp3::new(d, hidden, 7, device),
            activation: Relu::new(),
        }
    }

    /// One iteration. `real` is 1 for real nodes, 0 for padded ones.
    ///
    /// # Shapes
    /// - h: `[B, N, d]`, real: `[B, N]` → `[B, N, d]`
    fn forward(&self, h: Tensor<3>, real: Tensor<2>) -> Tensor<3> {
        let [b, n, d] = h.dims();
        let messages = self.activation.forward(
            self.message_self.forward(h.clone()).unsqueeze_dim::<4>(2)
                + self.message_other.forward(h.clone()).unsqueeze_dim::<4>(1),
        ); // [B, N, N, d]
        let w = real.clone().reshape([b, 1, n, 1]);
        let count = real.sum_dim(1).clamp_min(1.0).reshape([b, 1, 1]);
        let mean = (messages * w).sum_dim(2).reshape([b, n, d]) / count;
        h.clone()
            + self
                .activation
                .forward(self.update.forward(Tensor::cat(vec![h, mean], 2)))
    }
}

/// Node embeddings, the iterations, and the score head.
#[derive(Module, Debug)]
pub struct DglStyle {
    pointnet: PointNet,
    embed_given: Linear,
    embed_candidate: Linear,
    steps: Vec<GraphStep>,
    score_head: Mlp3,
    activation: Relu,
}

impl DglStyle {
    /// Builds the model: PointNet of `cfg.pointnet`, `cfg.graph_iterations` steps, heads of
    /// `cfg.head_hidden`.
    pub fn new(cfg: &FitConfig, device: &Device) -> DglStyle {
        let pointnet = PointNetConfig {
            widths: cfg.pointnet.clone(),
        }
        .init(device);
        let d = pointnet.out_dim();
        DglStyle {
            embed_given: LinearConfig::new(d + 7, d).init(device),
            embed_candidate: LinearConfig::new(d, d).init(device),
            steps: (0..cfg.graph_iterations)
                .map(|_| GraphStep::new(d, cfg.head_hidden, device))
                .collect(),
            score_head: Mlp3::new(d, cfg.head_hidden, 1, device),
            activation: Relu::new(),
            pointnet,
        }
    }

    /// # Shapes
    /// - input: see [`FitInput`] → logits `[B, C]`, poses `[B, C, 7]`, memory `[B, G, d]` (the
    ///   given parts' final nodes)
    pub fn forward(&self, input: &FitInput) -> FitOutput {
        let [b, g] = input.given_pad.dims();
        let [_, c] = input.cand_pad.dims();
        let features = self.pointnet.forward_clouds(input.clouds.clone());
        let given = per_slot(&features, input.given_cloud.clone(), b, g);
        let cands = per_slot(&features, input.cand_cloud.clone(), b, c);
        let hg = self.activation.forward(
            self.embed_given
                .forward(Tensor::cat(vec![given, input.given_poses.clone()], 2)),
        );
        let mut hc = self.activation.forward(self.embed_candidate.forward(cands));
        let real = Tensor::cat(vec![input.given_pad.clone(), input.cand_pad.clone()], 1)
            .bool_not()
            .float();
        // Candidates start at the identity pose, at the origin of the shape frame.
        let mut poses = pose_from_raw(Tensor::zeros([b, c, 7], &hc.device()));
        let mut hg = hg;
        for step in &self.steps {
            let h = Tensor::cat(vec![hg, hc + step.pose_in.forward(poses.clone())], 1);
            let h = step.forward(h, real.clone());
            let d = h.dims()[2];
            hg = h.clone().slice([0..b, 0..g, 0..d]);
            hc = h.slice([0..b, g..g + c, 0..d]);
            poses = pose_from_raw(step.pose_out.forward(hc.clone()));
        }
        let logits = self.score_head.forward(hc).reshape([b, c]);
        FitOutput {
            logits,
            poses,
            memory: hg,
        }
    }
}
