//! # fit-train
//!
//! The applications around FiT: configuration, device choice, the training engine,
//! checkpoints, the evaluation metrics (MA, SCD, PA, CA) and the paper's tables.
//!
//! - [`allocator`]: malloc settings for tensor-sized buffers.
//! - [`bench`]: the train-step benchmark (`fit-train --bench-step`).
//! - [`config`]: TOML configs (serde, unknown keys rejected, explicit defaults).
//! - [`device`]: `--device` / `BURN_DEVICE` → a Burn device.
//! - [`training`]: the training engine (`fit-train`) on burn-train's learner.
//! - [`loader`]: the training and validation data loaders (seeded per epoch and batch).
//! - [`trainee`]: the model with its training and validation steps.
//! - [`run_metrics`]: the loss terms and validation metrics burn-train tracks.
//! - [`run_log`]: `metrics.csv` and `curves.png`.
//! - [`renderer`]: progress bars and one line per epoch.
//! - [`checkpoint`]: burn-train checkpoints written atomically; naming and loading them.
//! - [`metrics`]: per-sample MA, SCD, PA, CA exactly as `docs/metrics.md` defines them.
//! - [`eval`]: evaluation over every missing-part combination and toolkit (`fit-eval`).
//! - [`complete`]: `fit-complete`, a user's assembly finished from their parts.
//! - [`calibration`]: the `--k auto` score threshold.
//! - [`baselines`]: the random and oracle references.
//! - [`tables`]: Table 1 and Table 3 as Markdown, JSON and CSV.
//! - [`render`]: pictures of evaluated samples (`fit-eval --render`).
//! - [`plot`]: training curves as a PNG.

pub mod allocator;
pub mod baselines;
pub mod bench;
pub mod calibration;
pub mod checkpoint;
pub mod complete;
pub mod config;
pub mod device;
pub mod eval;
pub mod loader;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod renderer;
pub mod run_log;
pub mod run_metrics;
pub mod tables;
pub mod trainee;
pub mod training;
