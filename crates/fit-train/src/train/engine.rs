//! The training engine behind `fit-train`, on burn-train's learner: AdamW over shuffled
//! batches of assemblies, each with k ~ U{1..k_max} missing parts and a training toolkit
//! (10 − k own parts + m2 from the other assemblies of the batch); bipartite matching; the
//! weighted loss ([`crate::train::trainee`]); validation (k = 1, original toolkit) after every epoch;
//! `metrics.csv` and `curves.png` ([`crate::train::run_log`]); checkpoints of the model, optimiser and
//! scheduler every epoch, keeping the last and the best by validation MA
//! ([`crate::train::checkpoint`]).
//!
//! Determinism: initialisation is seeded by `seed`; each epoch's shuffle, each batch's samples
//! and its dropout are seeded by `(seed, epoch, batch)` ([`crate::train::loader`]), so a run resumed
//! from its last checkpoint continues exactly as the uninterrupted run would.
//!
//! Several devices: burn-train's multi-device strategy; each device takes its share of every
//! batch and the gradients are summed on the first device (see [`crate::train::loader`]).

use std::path::PathBuf;
use std::sync::Arc;

use crate::error::{Error, Result, ResultExt};
use burn::optim::AdamWConfig;
use burn::prelude::*;
use burn::tensor::distributed::{DistributedConfig, ReduceOperation};
use burn::train::checkpoint::{
    ComposedCheckpointingStrategy, KeepLastNCheckpoints, MetricCheckpointingStrategy,
};
use burn::train::logger::FileMetricLogger;
use burn::train::metric::store::{Aggregate, Direction, Split as MetricSplit};
use burn::train::{
    ExecutionStrategy, Interrupter, Learner, MultiDeviceOptim, SupervisedTraining, TrainingStrategy,
};

use fit_data::partnet::Split;
use fit_data::prepared::Dataset;
use fit_data::toolkit::{ToolkitKind, TrainingDraw};

use crate::config::Config;
use crate::eval::calibration;
use crate::eval::limited_samples;
use crate::train::checkpoint::{self, AtomicCheckpointer};
use crate::train::loader::{TrainLoader, TrainPlan, ValLoader};
use crate::train::progress::BarRenderer;
use crate::train::run_log::{EpochRow, RunLog, read_rows, write_rows};
use crate::train::run_metrics::*;
use crate::train::trainee::Validation;

/// Options of a run besides the config.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Continue from the newest complete checkpoint in `OUT/checkpoint`.
    pub resume: bool,
    /// With `resume`: accept settings outside `[model]` and `[eval]` that differ from the
    /// run's recorded config (each is printed); without it such a resume is refused.
    pub allow_changes: bool,
    /// Show progress bars.
    pub progress: bool,
    /// Stop after this many epochs of this invocation (for tests of resuming); 0 = no limit.
    pub stop_after: usize,
    /// With several devices: burn-train's DDP strategy (a model replica per device, gradients
    /// all-reduced) instead of its multi-device strategy (gradients summed on the first device).
    pub ddp: bool,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Epoch rows (as in `metrics.csv`).
    pub epochs: Vec<EpochRow>,
    /// Where the run's files are.
    pub out: PathBuf,
}

/// One device, several devices with the optimiser on the first, or DDP (NCCL, CUDA only).
fn strategy(ad: &Device, devices: &[Device], ddp: bool) -> ExecutionStrategy {
    if devices.len() == 1 {
        ExecutionStrategy::SingleDevice(ad.clone())
    } else if ddp {
        // Sum: each shard's loss is already weighted by its share of the batch.
        ExecutionStrategy::ddp(
            devices.iter().map(|d| d.clone().autodiff()).collect(),
            DistributedConfig {
                all_reduce_op: ReduceOperation::Sum,
            },
        )
    } else {
        ExecutionStrategy::MultiDevice(
            devices.iter().map(|d| d.clone().autodiff()).collect(),
            MultiDeviceOptim::OptimMainDevice,
        )
    }
}

/// Trains as the config says on `devices` (one, or several for data parallelism), writing
/// into `cfg.train.out`.
pub fn train(
    cfg: &Config,
    config_text: &str,
    devices: &[Device],
    opts: &RunOptions,
) -> Result<RunReport> {
    let t = &cfg.train;
    let out = t.out.clone();
    let Some(device) = devices.first() else {
        return Err(Error::training(&out, "no device to train on"));
    };
    // Held to the end of the run: another training of this folder stops at once.
    let _lock = crate::train::lock::RunLock::acquire(&out)?;
    let RunStart {
        train_data,
        val_data,
        done,
        rows,
        last,
    } = start(cfg, config_text, devices, opts)?;
    if done >= last {
        return Ok(RunReport { epochs: rows, out });
    }

    let ad = device.clone().autodiff();
    let model = checkpoint::trainee(
        &cfg.model,
        &cfg.loss,
        Validation {
            batch: cfg.eval.batch_size,
            known_parts: cfg.eval.known_parts,
            frame: t.frame,
        },
        &ad,
        Some(t.seed),
    )?;
    let optim = AdamWConfig::new()
        .with_weight_decay(t.weight_decay as f32)
        .init();
    let steps = train_data.shapes.len().div_ceil(t.batch_size);
    let scheduler = t.scheduler((steps * t.epochs).max(1))?;
    let learner = Learner::new(model, optim, scheduler);

    let interrupter = Interrupter::new();
    let classes = val_data.manifest.classes.clone();
    let (train_loader, val_loader, val_shapes, n_val) =
        loaders(cfg, train_data, val_data, done, &interrupter);

    let run_log = RunLog::new(&out, rows, n_val, classes);
    let (rows, log_error) = (run_log.rows(), run_log.error.clone());
    let ckpt_dir = checkpoint::dir(&out);
    let keep = best_and_last();
    let strategy: TrainingStrategy<_> = strategy(&ad, devices, opts.ddp).into();
    let mut training = SupervisedTraining::new(&out, Arc::new(train_loader), Arc::new(val_loader))
        .with_interrupter(interrupter.clone())
        .with_training_strategy(strategy)
        .metric_train_numeric(MeanMetric::<Loss>::default())
        .metric_train_numeric(MeanMetric::<LossClass>::default())
        .metric_train_numeric(MeanMetric::<LossTrans>::default())
        .metric_train_numeric(MeanMetric::<LossRot>::default())
        .metric_train_numeric(MeanMetric::<LossShape>::default())
        .metric_train_numeric(MeanMetric::<LossSym>::default())
        .metric_train_numeric(MeanMetric::<LossRank>::default())
        .metric_train_numeric(MeanMetric::<LossRotMat>::default())
        .metric_valid_numeric(MeanMetric::<ValMa>::default())
        .metric_valid_numeric(MeanMetric::<ValScd>::default())
        .metric_valid_numeric(MeanMetric::<ValPa>::default())
        .metric_valid_numeric(MeanMetric::<ValCa>::default())
        .metric_valid_numeric(MeanMetric::<ValSelect>::default())
        .metric_valid(ClassPa::default())
        // burn's file logger first: it answers the best-epoch queries.
        .with_metric_logger(FileMetricLogger::new(&out))
        .with_metric_logger(run_log)
        .with_custom_checkpointers(
            AtomicCheckpointer::new(&ckpt_dir, "model"),
            AtomicCheckpointer::new(&ckpt_dir, "optim"),
            AtomicCheckpointer::new(&ckpt_dir, "scheduler"),
        )
        .with_checkpointing_strategy(keep)
        .renderer(Box::new(BarRenderer::new(opts.progress)))
        .num_epochs(last);
    if done > 0 {
        training = training.checkpoint(done);
    }
    let result = training.launch(learner);

    let rows = rows.lock().unwrap_or_else(|e| e.into_inner()).clone();
    finished(result, &log_error, &out)?;
    calibrate_best(cfg, &out, device, &val_shapes)?;
    Ok(RunReport { epochs: rows, out })
}

/// What a run starts from: its data, the epochs already done (a resumed run) and the last
/// epoch this call trains.
struct RunStart {
    train_data: Dataset,
    val_data: Dataset,
    done: usize,
    rows: Vec<EpochRow>,
    last: usize,
}

/// The run folder made (or resumed), the splits loaded and the devices checked.
fn start(
    cfg: &Config,
    config_text: &str,
    devices: &[Device],
    opts: &RunOptions,
) -> Result<RunStart> {
    let t = &cfg.train;
    std::fs::create_dir_all(&t.out).with_context(|| format!("creating {}", t.out.display()))?;
    let (train_data, val_data) = load_splits(cfg)?;
    check_devices(t.batch_size, devices, opts.ddp)?;
    let device = &devices[0];
    let (done, rows) = run_folder(cfg, config_text, opts.resume, opts.allow_changes, device)?;
    let last = if opts.stop_after > 0 {
        t.epochs.min(done + opts.stop_after)
    } else {
        t.epochs
    };
    Ok(RunStart {
        train_data,
        val_data,
        done,
        rows,
        last,
    })
}

/// The training and validation splits of `cfg.data.prep` (the training split truncated to
/// `train.max_train_shapes`); an empty training split is an error naming the folder.
fn load_splits(cfg: &Config) -> Result<(Dataset, Dataset)> {
    let t = &cfg.train;
    let mut train_data =
        Dataset::load(&cfg.data.prep, Split::Train).context("loading the training split")?;
    let val_data =
        Dataset::load(&cfg.data.prep, Split::Val).context("loading the validation split")?;
    if t.max_train_shapes > 0 {
        train_data.shapes.truncate(t.max_train_shapes);
    }
    if train_data.shapes.is_empty() {
        return Err(Error::input(
            &cfg.data.prep,
            "the training split has no shapes",
        ));
    }
    Ok((train_data, val_data))
}

/// Whether a batch of `batch_size` can be trained on `devices` (with DDP when `ddp`).
fn check_devices(batch_size: usize, devices: &[Device], ddp: bool) -> Result<()> {
    // burn 0.22 implements DDP's all-reduce for CUDA (and remote) devices only; elsewhere it
    // panics mid-launch.
    if ddp && devices.len() > 1 && !devices.iter().all(|d| format!("{d:?}").contains("Cuda")) {
        return Err(Error::Invalid(crate::config::invalid(
            "--ddp",
            format!(
                "burn 0.22 runs DDP's all-reduce on CUDA devices only; without --ddp the \
                 multi-device strategy trains on {devices:?}"
            ),
        )));
    }
    if batch_size < devices.len() {
        return Err(Error::Invalid(crate::config::invalid(
            "train.batch_size",
            format!(
                "{batch_size} is smaller than the {} devices it is split across",
                devices.len()
            ),
        )));
    }
    Ok(())
}

/// How `config.toml` notes a setting changed by a resume (`--allow-changes`).
const RESUMED_NOTE: &str = "# resumed after epoch ";

/// Sets up the run folder: checks a resumed run against its recorded config, clears what an
/// earlier run left after the resumed epoch, writes `config.toml` and the kept rows of
/// `metrics.csv`. Returns the epochs already done and their rows.
fn run_folder(
    cfg: &Config,
    config_text: &str,
    resume: bool,
    allow_changes: bool,
    device: &Device,
) -> Result<(usize, Vec<EpochRow>)> {
    let out = &cfg.train.out;
    let resumed = if resume {
        checkpoint::latest_complete(out)
    } else {
        None
    };
    let mut noted = String::new();
    if let Some(epoch) = resumed {
        let saved_path = out.join("config.toml");
        let saved_text = std::fs::read_to_string(&saved_path)
            .with_context(|| format!("{}: cannot resume", saved_path.display()))?;
        let saved = Config::parse(&saved_text, &saved_path)
            .with_context(|| format!("{}: cannot resume", out.display()))?;
        // Changes noted by earlier resumes stay at the top of the file.
        for line in saved_text.lines() {
            if line.starts_with(RESUMED_NOTE) {
                noted.push_str(line);
                noted.push('\n');
            }
        }
        if saved.model != cfg.model {
            return Err(Error::config(
                out.join("config.toml"),
                "the run was trained with a different [model]; resume with the config it was \
                 trained with",
            ));
        }
        // A changed draw, loss weight or schedule resumed silently makes a run that no config
        // describes (it happened: a preset resumed after its config had moved on).
        let changes = saved.training_changes(cfg);
        if !changes.is_empty() && !allow_changes {
            return Err(Error::config(
                out.join("config.toml"),
                format!(
                    "the run was trained with other settings ({}); resume with the config it \
                     was trained with, or pass --allow-changes",
                    changes.join("; ")
                ),
            ));
        }
        for change in &changes {
            eprintln!("resuming with a changed setting: {change}");
            // The recorded config says where it changed.
            noted.push_str(&format!("{RESUMED_NOTE}{epoch} with {change}\n"));
        }
        checkpoint::check_resumable(out, epoch, cfg, device)?;
    }
    let done = resumed.unwrap_or(0);
    checkpoint::clear_after(out, done)
        .with_context(|| format!("clearing {} after epoch {done}", out.display()))?;
    // A fresh start replaces the model, so the evaluations of the old one go with it (left,
    // they made the next `fit-eval` of other settings refuse to write).
    let old_eval = out.join("eval");
    if done == 0 && old_eval.is_dir() {
        std::fs::remove_dir_all(&old_eval)
            .with_context(|| format!("removing {}", old_eval.display()))?;
        eprintln!(
            "removed {}: the evaluations of the replaced run",
            old_eval.display()
        );
    }
    let csv_path = out.join("metrics.csv");
    let rows = if done > 0 {
        read_rows(&csv_path, done)
    } else {
        Vec::new()
    };
    fit_data::io::write_atomic(&out.join("config.toml"), |w| {
        w.write_all(noted.as_bytes())?;
        w.write_all(config_text.as_bytes())
    })?;
    write_rows(&csv_path, &rows).with_context(|| format!("writing {}", csv_path.display()))?;
    Ok((done, rows))
}

/// Keep the last checkpoint and the best by [`ValSelect`] (validation MA and PA together; PA
/// alone when the parts are known).
fn best_and_last() -> ComposedCheckpointingStrategy {
    ComposedCheckpointingStrategy::builder()
        .add(KeepLastNCheckpoints::new(1))
        .add(MetricCheckpointingStrategy::new(
            &MeanMetric::<ValSelect>::default(),
            Aggregate::Mean,
            Direction::Highest,
            MetricSplit::Valid,
        ))
        .build()
}

/// How a launched run ended: an error, a logger failure or an interruption (a non-finite
/// loss) become errors saying which checkpoint is kept.
fn finished<M>(
    result: burn::train::LearningResult<M>,
    log_error: &std::sync::Mutex<Option<String>>,
    out: &std::path::Path,
) -> Result<()> {
    if let Some(e) = result.error {
        return Err(Error::training(out, format!("training stopped: {e}")));
    }
    if let Some(e) = log_error.lock().unwrap_or_else(|e| e.into_inner()).take() {
        return Err(Error::training(out, e));
    }
    if let Some(stop) = result.interrupted {
        let reason = stop.reason.unwrap_or_else(|| "interrupted".into());
        let kept = match checkpoint::latest_complete(out) {
            Some(e) => format!(
                "the last good checkpoint (epoch {e}) is kept in {}",
                checkpoint::dir(out).display()
            ),
            None => "no checkpoint was written yet".into(),
        };
        return Err(Error::training(
            out,
            format!("{reason}; training stopped, {kept}"),
        ));
    }
    Ok(())
}

/// Calibrates the `--k auto` threshold of fit-complete on the best checkpoint.
fn calibrate_best(
    cfg: &Config,
    out: &std::path::Path,
    device: &Device,
    val_shapes: &[fit_data::prepared::PreparedShape],
) -> Result<()> {
    let t = &cfg.train;
    // The --k auto threshold of fit-complete, from the best checkpoint.
    if let Some(best) = checkpoint::best(out) {
        let fit = checkpoint::load(&checkpoint::Resolved::new(out, best, cfg), device)?;
        let cal = calibration::calibrate(
            &fit,
            device,
            val_shapes,
            // The counts a user's box may lack (1..=3, whatever the training's k_max), drawn
            // as a box of loose parts is: no copies of the given parts.
            calibration::CalibrationRun {
                k_max: 3,
                seed: cfg.eval.seed,
                limit: t.val_samples,
                batch_size: cfg.eval.batch_size,
                epoch: best,
                toolkit: fit_data::toolkit::ToolkitKind::Box,
                selection: crate::eval::Selection::Model,
            },
        );
        fit_data::io::write_json(&calibration::path(out), &cal)?;
    }
    Ok(())
}

/// The validation samples: k = 1, at most `train.val_samples` for each toolkit of
/// `train.val_toolkits`, one toolkit after the other (validation metrics are their means).
fn validation_samples(
    cfg: &Config,
    shapes: &[fit_data::prepared::PreparedShape],
) -> Vec<fit_data::toolkit::Sample> {
    let t = &cfg.train;
    // Checked by `Config::validate`; the default when a config was built by hand.
    let kinds = t
        .val_toolkit_kinds()
        .unwrap_or_else(|_| vec![ToolkitKind::Original]);
    kinds
        .into_iter()
        .flat_map(|kind| limited_samples(shapes, 1, kind, cfg.eval.seed, t.val_samples))
        .collect()
}

/// The training loader (from epoch `done + 1`) and the validation loader
/// ([`validation_samples`]), with the validation shapes and sample count.
fn loaders(
    cfg: &Config,
    train_data: Dataset,
    val_data: Dataset,
    done: usize,
    interrupter: &Interrupter,
) -> (
    TrainLoader,
    ValLoader,
    Arc<Vec<fit_data::prepared::PreparedShape>>,
    usize,
) {
    let t = &cfg.train;
    let plan = TrainPlan {
        batch_size: t.batch_size,
        draw: TrainingDraw {
            k_max: t.k_max,
            negatives: t.negatives,
            missing: t.missing,
            source: t.negative_source,
            no_negatives_share: t.no_negatives_share,
            no_copies_share: t.no_copies_share,
            distinct: t.distinct_parts,
        },
        seed: t.seed,
        classes: cfg.model.class_scope,
        frame: t.frame,
        augment: t.augment,
    };
    let train_loader = TrainLoader::new(
        Arc::new(train_data.shapes),
        plan,
        done + 1,
        interrupter.clone(),
    );
    let val_samples = validation_samples(cfg, &val_data.shapes);
    let n_val = val_samples.len();
    let val_shapes = Arc::new(val_data.shapes);
    let val_loader = ValLoader::new(val_shapes.clone(), val_samples, cfg.eval.batch_size);
    (train_loader, val_loader, val_shapes, n_val)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use super::*;

    /// `train.val_toolkits` decides which toolkits validation sees: the original ones by
    /// default, then both, each limited to `val_samples` and in the order named.
    #[test]
    fn validation_samples_follow_val_toolkits() {
        let shapes = crate::bench::shapes(6, 16, 3);
        let text = "[data]\nprep = \"x\"\n[train]\nval_samples = 8\n";
        let original = Config::parse(text, Path::new("c.toml")).unwrap();
        let only = validation_samples(&original, &shapes);
        assert_eq!(only.len(), 8);
        assert!(
            only.iter()
                .all(|s| s.toolkit.iter().all(|c| c.shape == s.shape))
        );

        let both = Config::parse(
            &format!("{text}val_toolkits = [\"original\", \"blended\"]\n"),
            Path::new("c.toml"),
        )
        .unwrap();
        let samples = validation_samples(&both, &shapes);
        assert_eq!(samples.len(), 16);
        assert_eq!(
            samples[..8],
            only[..],
            "the original samples come first, unchanged"
        );
        // The blended ones hold other assemblies' parts.
        assert!(
            samples[8..]
                .iter()
                .all(|s| s.toolkit.iter().any(|c| c.shape != s.shape))
        );

        for bad in ["[]", "[\"blended\", \"blended\"]", "[\"mixed\"]"] {
            let err = Config::parse(
                &format!("{text}val_toolkits = {bad}\n"),
                Path::new("c.toml"),
            )
            .unwrap_err()
            .to_string();
            assert!(err.contains("train.val_toolkits"), "{bad}: {err}");
        }
    }
}
