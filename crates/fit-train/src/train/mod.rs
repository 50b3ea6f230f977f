//! Training (`fit-train`): the engine on burn-train's learner and everything a run writes.
//!
//! - [`engine`]: burn-train's `SupervisedTraining` set up and launched; resume; calibration.
//! - [`trainee`]: the model with its train step (match, loss) and validation step.
//! - [`loader`]: training and validation data loaders (seeded per epoch and batch; device
//!   shares).
//! - `run_metrics` (internal): the loss terms and validation MA/SCD/PA/CA as burn-train metrics.
//! - [`run_log`]: `metrics.csv` and `curves.png`.
//! - `progress` (internal): progress bars and one line per epoch (burn-train's renderer).
//! - [`checkpoint`]: atomic checkpoints; naming, resolving and loading them.

pub mod checkpoint;
pub mod engine;
pub mod loader;
pub mod lock;
pub(crate) mod progress;
pub mod run_log;
pub(crate) mod run_metrics;
pub mod trainee;
