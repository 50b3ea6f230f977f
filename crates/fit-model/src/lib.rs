//! # fit-model
//!
//! FiT (Finishing the incomplete 3D assembly with Transformer) as Burn modules, plus the
//! training objective. Nothing here reads files.
//!
//! - [`pointnet`]: the shared per-part PointNet.
//! - [`position`]: part-aware positional encoding (inter- / intra-class), concatenated.
//! - [`dropout`]: dropout with masks from a per-thread generator (two workers stay
//!   deterministic), and the attention / feed-forward forwards that use it.
//! - [`encoder`]: self-attention over the given parts, with pose concatenation.
//! - [`decoder`]: candidates as queries, self-attention and cross-attention to the memory.
//! - [`heads`]: score and pose predictors.
//! - [`anchor`]: the anchored translation (a switch beyond the paper).
//! - [`fit`]: the whole model, its configuration, and [`Model`] (FiT or a baseline).
//! - [`baselines`]: the paper's learned baselines (global feature, Complement, DGL-style).
//! - [`input`]: fit-data batches as tensors.
//! - [`geometry`]: quaternions, poses and mirrors as differentiable tensor ops.
//! - [`chamfer`]: part-level (dense) and shape-level (nearest neighbours + gather) Chamfer.
//! - `nearest` (with a cubecl backend: `wgpu`, `vulkan`, `metal`, `cuda`): the neighbours'
//!   indices from a `#[cube]` kernel, so Chamfer on a GPU stays on it.
//! - [`matcher`]: bipartite part matching (Kuhn–Munkres: `fit_data::assignment`).
//! - [`loss`]: L_c, L_t, L_r, L_s, L_sym and their weighted sum.

pub mod anchor;
pub mod baselines;
pub mod chamfer;
pub mod decoder;
pub mod dropout;
pub mod encoder;
pub mod fit;
pub mod geometry;
pub mod heads;
pub mod input;
pub mod loss;
pub mod matcher;
#[cfg(feature = "cube")]
pub mod nearest;
pub mod pointnet;
pub mod position;
pub mod relation;

pub use dropout::seed_dropout;
pub use fit::{ClassScope, ConfigError, Fit, FitConfig, FitOutput, Model, ModelKind, Network};
pub use input::FitInput;
pub use loss::{FitLoss, LossConfig};
