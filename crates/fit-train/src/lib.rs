//! # fit-train
//!
//! The applications around FiT, grouped by subsystem as burn-train is:
//!
//! - [`train`]: the training engine (`fit-train`) on burn-train's learner — the engine, the
//!   trainee (train and validation steps), data loaders, the tracked run metrics, the run log
//!   (`metrics.csv`, `curves.png`), progress output and checkpoints.
//! - [`eval`]: evaluation (`fit-eval`) — the per-sample metrics (MA, SCD, PA, CA), Table 1 /
//!   Table 3, the random and oracle references, the `--k auto` calibration and pictures of
//!   evaluated samples.
//! - [`complete`]: `fit-complete`, a user's assembly finished from their parts.
//! - [`bundle`]: model folders (`models/chair`: safetensors weights and a card), written by
//!   `fit-train export` and read by `fit-complete --model`.
//! - [`config`]: TOML configs (serde, unknown keys rejected, explicit defaults, `--set`).
//! - [`device`]: `--device` / `BURN_DEVICE` → a Burn device.
//! - [`error`]: the library's error type (`thiserror`; `anyhow` is for the binaries).
//! - [`mod@bench`]: the train-step benchmark (`fit-train --bench-step`).
//! - [`allocator`]: malloc settings for tensor-sized buffers.
//! - [`plot`]: training curves and the paper's Fig. 3(a) as PNGs.
//! - [`table`]: the paper's comparison tables as one command (`fit-eval table N`): variants
//!   trained, evaluated, reused and put side by side.

pub mod allocator;
pub mod bench;
pub mod bundle;
pub mod complete;
pub mod config;
pub mod device;
pub mod error;
pub mod eval;
pub mod plot;
pub mod table;
pub mod train;
