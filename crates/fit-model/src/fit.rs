//! The whole model (paper Fig. 1): PointNet features + part-aware positions → encoder over the
//! given parts (memory) → decoder with the candidates as queries → score and pose predictors.

use burn::prelude::*;
use serde::{Deserialize, Serialize};

pub use fit_data::batch::ClassScope;

use crate::anchor::AnchorTranslation;
use crate::baselines::{Complement, GlobalFeature};
use crate::decoder::Decoder;
use crate::encoder::{Encoder, LayerShape, PoseInputs};
use crate::heads::{Mlp3, pose_from_raw};
use crate::input::FitInput;
use crate::pointnet::{PointNet, PointNetBackward, PointNetConfig, per_slot};
use crate::position::PartPositionEncoding;
use crate::relation::RelationKind;

/// Where the given parts' poses are concatenated (paper Table 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseConcat {
    /// Nowhere.
    None,
    /// At the input of every encoder layer.
    Encoder,
    /// To the memory (the encoder's output).
    Memory,
    /// Both.
    Both,
}

/// How FiT predicts a candidate's translation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Translation {
    /// Regressed by the pose head (the paper).
    Direct,
    /// The pose head's offset added to an attention-weighted, linearly mapped mix of the given
    /// parts' translations ([`crate::anchor`]).
    Anchored,
    /// As `Anchored`, with half of the heads sigmoid-gated sums instead of softmax means, so
    /// a missing member of a symmetric group can be placed as minus the sum of the given
    /// members ([`crate::anchor`]).
    Relational,
}

/// An invalid `[model]` configuration; the message names the field.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// Which model a config builds: FiT, or one of the paper's learned baselines (Table 2; see
/// `docs/baselines.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// FiT (the default).
    Fit,
    /// One PointNet feature of the whole incomplete shape with each candidate's ("Single
    /// Image" row, on point clouds).
    GlobalFeature,
    /// Embeddings of the shape and of each candidate, scored by similarity (after Sung et al.
    /// 2017).
    Complement,
    /// FiT with graph message passing in place of its self- and cross-attention modules
    /// (after Zhan et al. 2020, as the paper adapts it).
    Dgl,
}

/// Model hyper-parameters. Parsed from the `[model]` table of a TOML config; every field has
/// an explicit default (the paper's settings where it gives them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// The model: `fit` (default), `global_feature`, `complement` or `dgl`.
    pub kind: ModelKind,
    /// PointNet widths (paper: a vanilla PointNet to 256-d).
    pub pointnet: Vec<usize>,
    /// Which points PointNet's pass with gradients runs on: `auto` (default: each cloud's
    /// critical points when it has more than twice as many points as features), `dense` (every
    /// point) or `critical`. The same features and gradients up to rounding; see `pointnet/mod.rs`.
    pub pointnet_backward: PointNetBackward,
    /// Channels of each of the two positional encodings (inter, intra); 0 disables them.
    pub position_dim: usize,
    /// Attention heads; must divide the model width `pointnet[-1] + 2·position_dim`.
    pub heads: usize,
    /// Encoder layers (paper: 3).
    pub encoder_layers: usize,
    /// Decoder layers (paper: 3).
    pub decoder_layers: usize,
    /// Feed-forward width inside the transformer layers.
    pub ff_dim: usize,
    /// Dropout in the transformer layers (Burn's default, 0.1).
    pub dropout: f64,
    /// Pose concatenation (paper: both).
    pub pose_concat: PoseConcat,
    /// Self-attention among the candidates in the decoder (paper: on).
    pub decoder_self_attention: bool,
    /// Hidden width of the two predictors (paper: 256).
    pub head_hidden: usize,
    /// Pre-norm transformer layers (`false`: post-norm, the original transformer's, as the
    /// paper's "standard transformer").
    pub norm_first: bool,
    /// Width of the pose MLP that embeds the given parts' poses before they are concatenated
    /// (0: the raw 7-d pose, the paper's form).
    pub pose_mlp: usize,
    /// Fourier octaves of the translation at the pose MLP's input (0: none; needs `pose_mlp`).
    pub pose_frequencies: usize,
    /// Translation parameterisation: `direct` (the paper), `anchored` or `relational` (see
    /// `anchor.rs`).
    pub translation: Translation,
    /// Heads of the anchoring attention (`translation = "anchored"` or `"relational"`).
    pub anchor_heads: usize,
    /// Over which parts the part-aware classes are computed: `joint` (given parts and
    /// toolkit together) or `separate` (each set alone; see `docs/model.md`).
    pub class_scope: ClassScope,
    /// Pose-aware refinement layers after the decoder (0: none, the paper): each candidate's
    /// query is re-embedded with its predicted pose and passes this many more decoder layers,
    /// whose output gives the score and a translation correction (see [`Refinement`]).
    pub refine_layers: usize,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            pointnet: vec![64, 128, 256],
            pointnet_backward: PointNetBackward::Auto,
            position_dim: 16,
            heads: 8,
            encoder_layers: 3,
            decoder_layers: 3,
            ff_dim: 1024,
            dropout: 0.1,
            pose_concat: PoseConcat::Both,
            decoder_self_attention: true,
            head_hidden: 256,
            kind: ModelKind::Fit,
            class_scope: ClassScope::Joint,
            norm_first: false,
            pose_mlp: 0,
            pose_frequencies: 0,
            translation: Translation::Direct,
            anchor_heads: 4,
            refine_layers: 0,
        }
    }
}

impl FitConfig {
    /// Width of the transformer: PointNet feature plus the two positional encodings.
    pub fn d_model(&self) -> usize {
        self.pointnet.last().copied().unwrap_or(3) + 2 * self.position_dim
    }

    /// Checks the configuration; the message names the offending field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.pointnet.is_empty() || self.pointnet.contains(&0) {
            return Err(ConfigError(format!(
                "model.pointnet must be non-empty positive widths, got {:?}",
                self.pointnet
            )));
        }
        if self.heads == 0 || !self.d_model().is_multiple_of(self.heads) {
            return Err(ConfigError(format!(
                "model.heads = {} must divide the model width {} (pointnet[-1] + 2·position_dim)",
                self.heads,
                self.d_model()
            )));
        }
        if !(0.0..1.0).contains(&self.dropout) {
            return Err(ConfigError(format!(
                "model.dropout must be in [0, 1), got {}",
                self.dropout
            )));
        }
        if self.ff_dim == 0 || self.head_hidden == 0 {
            return Err(ConfigError(
                "model.ff_dim and model.head_hidden must be positive".into(),
            ));
        }
        if self.pose_mlp > 0 && self.pose_mlp < 8 {
            return Err(ConfigError(format!(
                "model.pose_mlp must be 0 (raw poses) or at least 8, got {}",
                self.pose_mlp
            )));
        }
        if self.pose_frequencies > 0 && self.pose_mlp == 0 {
            return Err(ConfigError(
                "model.pose_frequencies needs a pose MLP (model.pose_mlp ≥ 8)".into(),
            ));
        }
        if self.translation != Translation::Direct && self.anchor_heads == 0 {
            return Err(ConfigError(
                "model.anchor_heads must be positive for translation = anchored or relational"
                    .into(),
            ));
        }
        Ok(())
    }

    /// Builds the model the config names, or says which field is invalid.
    pub fn try_init(&self, device: &Device) -> Result<Model, ConfigError> {
        self.validate()?;
        Ok(self.build(device))
    }

    /// Builds the model of a configuration known to be valid (tests, benchmarks). Panics on
    /// an invalid one; configurations from users go through [`FitConfig::try_init`].
    pub fn init(&self, device: &Device) -> Model {
        self.try_init(device)
            .unwrap_or_else(|e| panic!("invalid FiT configuration: {e}"))
    }

    fn build(&self, device: &Device) -> Model {
        let net = match self.kind {
            ModelKind::Fit => Network::Fit(Fit::new(self, device)),
            ModelKind::GlobalFeature => Network::GlobalFeature(GlobalFeature::new(self, device)),
            ModelKind::Complement => Network::Complement(Complement::new(self, device)),
            ModelKind::Dgl => Network::Dgl(Fit::new(self, device)),
        };
        Model {
            net,
            class_scope: self.class_scope,
        }
    }
}

/// A model of [`ModelKind`] with the input convention it was trained with (the scope of its
/// part-aware classes), one module type so that training, checkpoints and evaluation serve
/// them all.
#[derive(Module, Debug)]
pub struct Model {
    /// The network.
    pub net: Network,
    /// How batches for this model compute their part-aware classes.
    #[module(skip)]
    pub class_scope: ClassScope,
}

/// The networks of [`ModelKind`].
// One network per model, built once: the size difference of the variants costs nothing, and
// boxing a Burn module would complicate its record.
#[allow(clippy::large_enum_variant)]
#[derive(Module, Debug)]
pub enum Network {
    /// FiT.
    Fit(Fit),
    /// The global-feature baseline.
    GlobalFeature(GlobalFeature),
    /// The Complement baseline.
    Complement(Complement),
    /// The DGL baseline: FiT with graph relations ([`RelationKind::Graph`]).
    Dgl(Fit),
}

impl Model {
    /// Scores and poses for every candidate of every sample.
    ///
    /// # Shapes
    /// - input: see [`FitInput`] (`B` samples, `G` given slots, `C` candidate slots)
    /// - output: logits `[B, C]`, poses `[B, C, 7]`, memory `[B, G′, d]` (the model's summary
    ///   of the given parts: FiT's memory, a baseline's shape feature or given-part nodes)
    pub fn forward(&self, input: &FitInput) -> FitOutput {
        match &self.net {
            Network::Fit(m) => m.forward(input),
            Network::GlobalFeature(m) => m.forward(input),
            Network::Complement(m) => m.forward(input),
            Network::Dgl(m) => m.forward(input),
        }
    }

    /// Collates samples the way this model reads them (its [`ClassScope`]).
    pub fn collate(
        &self,
        shapes: &[fit_data::prepared::PreparedShape],
        samples: &[fit_data::toolkit::Sample],
    ) -> fit_data::batch::Batch {
        fit_data::batch::Batch::collate_with(shapes, samples, self.class_scope)
    }
}

/// Pose-aware refinement (`model.refine_layers`, not in the paper; after DETR's iterative box
/// refinement): the decoder's query of each candidate is concatenated with its predicted pose
/// (detached, as Deformable DETR detaches its reference boxes) and projected back, then passes
/// more decoder layers over the same memory. Cross-attention can now compare where a candidate
/// is going with where the given parts are — a leg placed at an occupied corner, or a part
/// whose size does not fit the place — which the first pass, blind to its own prediction,
/// cannot. The refined query gives the score and a translation correction (a head whose
/// output starts at 0).
#[derive(Module, Debug)]
pub struct Refinement {
    pose_in: burn::nn::Linear,
    decoder: Decoder,
    delta_t: Mlp3,
}

impl Refinement {
    fn new(shape: &LayerShape, cfg: &FitConfig, device: &Device) -> Refinement {
        Refinement {
            pose_in: burn::nn::LinearConfig::new(shape.d_model + 7, shape.d_model).init(device),
            decoder: Decoder::new(shape, cfg.refine_layers, cfg.decoder_self_attention, device),
            delta_t: Mlp3::zero_output(shape.d_model, cfg.head_hidden, 3, device),
        }
    }

    /// The refined queries and the refined poses.
    ///
    /// # Shapes
    /// - q: `[B, C, d]`, poses: `[B, C, 7]`, q_pad: `[B, C]`, memory: `[B, G, d]`,
    ///   memory_pad: `[B, G]` → (`[B, C, d]`, `[B, C, 7]`)
    fn forward(
        &self,
        q: Tensor<3>,
        poses: Tensor<3>,
        q_pad: Tensor<2, Bool>,
        memory: Tensor<3>,
        memory_pad: Tensor<2, Bool>,
    ) -> (Tensor<3>, Tensor<3>) {
        let [b, c, _] = q.dims();
        let q = self
            .pose_in
            .forward(Tensor::cat(vec![q, poses.clone().detach()], 2));
        let q = self.decoder.forward(q, q_pad, memory, memory_pad);
        let t = poses.clone().slice([0..b, 0..c, 0..3]) + self.delta_t.forward(q.clone());
        let rot = poses.slice([0..b, 0..c, 3..7]);
        (q, Tensor::cat(vec![t, rot], 2))
    }
}

/// FiT (paper Fig. 1).
#[derive(Module, Debug)]
pub struct Fit {
    pointnet: PointNet,
    encoder: Encoder,
    decoder: Decoder,
    score_head: Mlp3,
    pose_head: Mlp3,
    position: Option<PartPositionEncoding>,
    anchor: Option<AnchorTranslation>,
    refine: Option<Refinement>,
}

/// The model's predictions.
#[derive(Debug, Clone)]
pub struct FitOutput {
    /// `[B, C]` classification logits.
    pub logits: Tensor<2>,
    /// `[B, C, 7]` poses `[t ; unit q]` in the assembly's (normalised) frame.
    pub poses: Tensor<3>,
    /// `[B, G, d]` the encoder's memory (exposed for the ablation tests).
    pub memory: Tensor<3>,
}

impl FitOutput {
    /// `[B, C]` scores in (0, 1).
    pub fn scores(&self) -> Tensor<2> {
        burn::tensor::activation::sigmoid(self.logits.clone())
    }
}

impl Fit {
    /// Builds FiT from a config: with attention, or with graph relations for `kind = dgl`.
    pub fn new(cfg: &FitConfig, device: &Device) -> Fit {
        let relation = match cfg.kind {
            ModelKind::Dgl => RelationKind::Graph,
            _ => RelationKind::Attention,
        };
        let shape = LayerShape {
            d_model: cfg.d_model(),
            heads: cfg.heads,
            d_ff: cfg.ff_dim,
            dropout: cfg.dropout,
            norm_first: cfg.norm_first,
            pose_mlp: cfg.pose_mlp,
            pose_frequencies: cfg.pose_frequencies,
            relation,
        };
        let (layers, memory) = match cfg.pose_concat {
            PoseConcat::None => (false, false),
            PoseConcat::Encoder => (true, false),
            PoseConcat::Memory => (false, true),
            PoseConcat::Both => (true, true),
        };
        Fit {
            pointnet: PointNetConfig {
                widths: cfg.pointnet.clone(),
                backward: cfg.pointnet_backward,
            }
            .init(device),
            encoder: Encoder::new(
                &shape,
                cfg.encoder_layers,
                PoseInputs { layers, memory },
                device,
            ),
            decoder: Decoder::new(
                &shape,
                cfg.decoder_layers,
                cfg.decoder_self_attention,
                device,
            ),
            score_head: Mlp3::new(shape.d_model, cfg.head_hidden, 1, device),
            pose_head: Mlp3::new(shape.d_model, cfg.head_hidden, 7, device),
            position: (cfg.position_dim > 0)
                .then(|| PartPositionEncoding::new(cfg.position_dim, device)),
            anchor: (cfg.translation != Translation::Direct).then(|| {
                AnchorTranslation::new(
                    shape.d_model,
                    cfg.anchor_heads,
                    cfg.translation == Translation::Relational,
                    device,
                )
            }),
            refine: (cfg.refine_layers > 0).then(|| Refinement::new(&shape, cfg, device)),
        }
    }

    /// Per-slot features: the slot's cloud's PointNet feature, then its positions.
    fn features(
        &self,
        cloud_features: &Tensor<2>,
        index: Tensor<1, Int>,
        inter: Tensor<2, Int>,
        intra: Tensor<2, Int>,
    ) -> Tensor<3> {
        let [b, s] = inter.dims();
        let f = per_slot(cloud_features, index, b, s);
        match &self.position {
            Some(pe) => Tensor::cat(vec![f, pe.forward(inter, intra)], 2),
            None => f,
        }
    }

    /// Scores and poses for every candidate of every sample.
    ///
    /// # Shapes
    /// - input: see [`FitInput`] (`B` samples, `G` given slots, `C` candidate slots)
    /// - output: logits `[B, C]`, poses `[B, C, 7]`, memory `[B, G, d]`
    pub fn forward(&self, input: &FitInput) -> FitOutput {
        // PointNet once per distinct cloud of the batch (see `FitInput`).
        let clouds = self.pointnet.forward_clouds(input.clouds.clone());
        let given = self.features(
            &clouds,
            input.given_cloud.clone(),
            input.given_inter.clone(),
            input.given_intra.clone(),
        );
        let memory =
            self.encoder
                .forward(given, input.given_poses.clone(), input.given_pad.clone());
        let cands = self.features(
            &clouds,
            input.cand_cloud.clone(),
            input.cand_inter.clone(),
            input.cand_intra.clone(),
        );
        let q = self.decoder.forward(
            cands,
            input.cand_pad.clone(),
            memory.clone(),
            input.given_pad.clone(),
        );
        let [b, c, _] = q.dims();
        let mut poses = pose_from_raw(self.pose_head.forward(q.clone()));
        if let Some(anchor) = &self.anchor {
            let [_, g, _] = memory.dims();
            let given_t = input.given_poses.clone().slice([0..b, 0..g, 0..3]);
            let t = anchor.forward(q.clone(), memory.clone(), given_t, input.given_pad.clone());
            let offset = poses.clone().slice([0..b, 0..c, 0..3]);
            let rot = poses.slice([0..b, 0..c, 3..7]);
            poses = Tensor::cat(vec![offset + t, rot], 2);
        }
        let q = match &self.refine {
            Some(refine) => {
                let (q, refined) = refine.forward(
                    q,
                    poses,
                    input.cand_pad.clone(),
                    memory.clone(),
                    input.given_pad.clone(),
                );
                poses = refined;
                q
            }
            None => q,
        };
        let logits = self.score_head.forward(q).reshape([b, c]);
        FitOutput {
            logits,
            poses,
            memory,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_untrained_refinement_keeps_the_poses_and_rescores() {
        let device = Device::default();
        let cfg = FitConfig {
            pointnet: vec![8, 16],
            position_dim: 4,
            heads: 2,
            ff_dim: 16,
            head_hidden: 16,
            dropout: 0.0,
            refine_layers: 1,
            ..FitConfig::default()
        };
        let shape = LayerShape {
            d_model: cfg.d_model(),
            heads: cfg.heads,
            d_ff: cfg.ff_dim,
            dropout: 0.0,
            norm_first: false,
            pose_mlp: 0,
            pose_frequencies: 0,
            relation: RelationKind::Attention,
        };
        let refine = Refinement::new(&shape, &cfg, &device);
        let d = cfg.d_model();
        let q = Tensor::<3>::random([2, 3, d], burn::tensor::Distribution::Default, &device);
        let memory = Tensor::<3>::random([2, 4, d], burn::tensor::Distribution::Default, &device);
        let poses = Tensor::<3>::random([2, 3, 7], burn::tensor::Distribution::Default, &device);
        let no_pad = |n: usize| {
            Tensor::<2, Bool>::from_data(
                burn::tensor::TensorData::new(vec![false; 2 * n], [2, n]),
                &device,
            )
        };
        let (refined_q, refined) =
            refine.forward(q.clone(), poses.clone(), no_pad(3), memory, no_pad(4));
        assert_eq!(refined_q.dims(), [2, 3, d]);
        let (a, b): (Vec<f32>, Vec<f32>) = (
            refined.into_data().try_to_vec().unwrap(),
            poses.into_data().try_to_vec().unwrap(),
        );
        assert_eq!(a, b, "the translation correction starts at zero");
        let moved: f32 = (refined_q - q).abs().sum().into_scalar();
        assert!(moved > 1e-3, "the refined query is a new query");
    }
}
