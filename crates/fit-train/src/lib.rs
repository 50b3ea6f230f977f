//! # fit-train
//!
//! The applications around FiT: configuration, device choice, the training engine,
//! checkpoints, the evaluation metrics (MA, SCD, PA, CA) and the paper's tables.
//!
//! - [`bench`]: the train-step benchmark (`fit-train --bench-step`).
//! - [`config`]: TOML configs (serde, unknown keys rejected, explicit defaults).
//! - [`device`]: `--device` / `BURN_DEVICE` → a Burn device.
//! - [`training`]: the training loop (`fit-train`).
//! - [`checkpoint`]: model + optimiser + progress, written atomically.
//! - [`metrics`]: per-sample MA, SCD, PA, CA exactly as `docs/metrics.md` defines them.
//! - [`eval`]: evaluation over every missing-part combination and toolkit (`fit-eval`).
//! - [`tables`]: Table 1 and Table 3 as Markdown, JSON and CSV.
//! - [`plot`]: training curves as a PNG.

pub mod bench;
pub mod checkpoint;
pub mod config;
pub mod device;
pub mod eval;
pub mod metrics;
pub mod plot;
pub mod tables;
pub mod training;
