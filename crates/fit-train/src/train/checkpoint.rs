//! Checkpoints, as burn-train writes them: `RUN/checkpoint/{model,optim,scheduler}-E.bpk`
//! (burnpack records of the model, the AdamW state and the learning-rate scheduler after
//! epoch E). The last epoch and the best one by validation MA are kept.
//!
//! Each file is written beside its final name and renamed into place ([`AtomicCheckpointer`]),
//! so a killed run never leaves a half-written checkpoint. Resuming takes the newest epoch
//! whose three files are all present.
//!
//! Users name a checkpoint by its run folder (the best epoch) or by a model file
//! (`RUN/checkpoint/model-E.bpk`); the model configuration comes from the run's
//! `config.toml`, so a checkpoint is usable without the config it was trained with.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result, ResultExt};
use burn::module::Module;
use burn::prelude::Device;
use burn::store::ModuleRecord;
use burn::train::checkpoint::{Checkpoint, Checkpointer, CheckpointerError};

use fit_model::{FitConfig, LossConfig, Model};

use crate::config::Config;
use crate::train::trainee::{Trainee, Validation};

/// The checkpoint folder of a run.
pub fn dir(run: &Path) -> PathBuf {
    run.join("checkpoint")
}

/// The file of one record kind (`model`, `optim`, `scheduler`) after `epoch`.
pub fn file(run: &Path, kind: &str, epoch: usize) -> PathBuf {
    dir(run).join(format!("{kind}-{epoch}.bpk"))
}

/// A burn-train checkpointer that writes `NAME-E.bpk` atomically (temp file, then rename).
pub struct AtomicCheckpointer {
    dir: PathBuf,
    name: String,
}

impl AtomicCheckpointer {
    /// Records named `name` in `dir` (created if needed).
    pub fn new(dir: &Path, name: &str) -> Self {
        AtomicCheckpointer {
            dir: dir.to_path_buf(),
            name: name.to_string(),
        }
    }

    fn path(&self, epoch: usize) -> PathBuf {
        self.dir.join(format!("{}-{epoch}.bpk", self.name))
    }
}

impl<R: Checkpoint> Checkpointer<R> for AtomicCheckpointer {
    fn save(&self, epoch: usize, record: R) -> Result<(), CheckpointerError> {
        std::fs::create_dir_all(&self.dir).map_err(CheckpointerError::IOError)?;
        let path = self.path(epoch);
        let tmp = self.dir.join(format!(".{}-{epoch}.bpk.tmp", self.name));
        record.save(tmp.clone())?;
        std::fs::rename(&tmp, &path).map_err(CheckpointerError::IOError)
    }

    fn restore(&self, epoch: usize) -> Result<R, CheckpointerError> {
        R::load(self.path(epoch))
    }

    fn delete(&self, epoch: usize) -> Result<(), CheckpointerError> {
        match std::fs::remove_file(self.path(epoch)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(CheckpointerError::IOError(e))
            }
            _ => Ok(()),
        }
    }
}

/// Epochs with a model file, ascending.
pub fn model_epochs(run: &Path) -> Vec<usize> {
    let mut epochs: Vec<usize> = std::fs::read_dir(dir(run))
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()?
                .strip_prefix("model-")?
                .strip_suffix(".bpk")?
                .parse()
                .ok()
        })
        .collect();
    epochs.sort_unstable();
    epochs
}

/// The newest epoch whose model, optimiser and scheduler records all exist (to resume from).
pub fn latest_complete(run: &Path) -> Option<usize> {
    model_epochs(run).into_iter().rev().find(|&e| {
        ["optim", "scheduler"]
            .iter()
            .all(|k| file(run, k, e).is_file())
    })
}

/// Removes what a run wrote after `epoch` (all of it for 0): checkpoint records, burn's
/// per-epoch logs and the calibration, so a fresh or resumed run never mixes with leftovers of
/// an earlier one (a killed epoch's partial logs, another run's checkpoints).
pub fn clear_after(run: &Path, epoch: usize) -> std::io::Result<()> {
    let number = |name: &str, prefix: &str, suffix: &str| {
        name.strip_prefix(prefix)?
            .strip_suffix(suffix)?
            .parse::<usize>()
            .ok()
    };
    for entry in std::fs::read_dir(dir(run)).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if ["model-", "optim-", "scheduler-"]
            .iter()
            .any(|p| number(&name, p, ".bpk").is_some_and(|e| e > epoch))
        {
            std::fs::remove_file(entry.path())?;
        }
    }
    for split in ["train", "valid"] {
        for entry in std::fs::read_dir(run.join(split))
            .into_iter()
            .flatten()
            .flatten()
        {
            if number(&entry.file_name().to_string_lossy(), "epoch-", "").is_some_and(|e| e > epoch)
            {
                std::fs::remove_dir_all(entry.path())?;
            }
        }
    }
    match std::fs::remove_file(crate::eval::calibration::path(run)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

/// The best epoch with a model file: highest mean of validation MA and PA in `metrics.csv` —
/// PA alone when the run validated with the missing parts known and measured no MA — the
/// earliest on ties (burn-train's rule); the newest when the CSV has no usable rows.
pub fn best(run: &Path) -> Option<usize> {
    let epochs = model_epochs(run);
    let rows: Vec<_> = crate::train::run_log::read_rows(&run.join("metrics.csv"), usize::MAX)
        .into_iter()
        .filter(|r| epochs.contains(&r.epoch))
        .collect();
    let mut best: Option<(f64, usize)> = None;
    for r in &rows {
        let v = crate::train::run_metrics::selection_score(r.val.ma, r.val.pa);
        if v.is_finite() && best.is_none_or(|(b, _)| v > b) {
            best = Some((v, r.epoch));
        }
    }
    best.map(|(_, e)| e).or_else(|| epochs.last().copied())
}

/// A checkpoint a user named, resolved to a file and the model it holds.
#[derive(Debug, Clone)]
pub struct Resolved {
    /// The run folder.
    pub run: PathBuf,
    /// The epoch.
    pub epoch: usize,
    /// The model record.
    pub model_file: PathBuf,
    /// The model configuration (from the run's `config.toml`).
    pub model: FitConfig,
    /// Whether the run was trained and validated with the missing parts known
    /// (`eval.known_parts`, the pose-only setting).
    pub known_parts: bool,
    /// The frame the run was trained in (`train.frame`).
    pub frame: fit_data::frame::Frame,
}

impl Resolved {
    /// Epoch `epoch` of the run in `run`, trained with `config`.
    pub fn new(run: &Path, epoch: usize, config: &Config) -> Resolved {
        Resolved {
            run: run.to_path_buf(),
            epoch,
            model_file: file(run, "model", epoch),
            model: config.model.clone(),
            known_parts: config.eval.known_parts,
            frame: config.train.frame,
        }
    }
}

/// Resolves a run folder (its best epoch) or a `RUN/checkpoint/model-E.bpk` file.
pub fn resolve(path: &Path) -> Result<Resolved> {
    let (run, epoch) = if path.is_dir() {
        let epoch = best(path).ok_or_else(|| {
            Error::checkpoint(
                path,
                "no checkpoint in this run folder (expected checkpoint/model-E.bpk)",
            )
        })?;
        (path.to_path_buf(), epoch)
    } else if path.is_file() {
        let epoch = path
            .file_name()
            .and_then(|n| {
                n.to_str()?
                    .strip_prefix("model-")?
                    .strip_suffix(".bpk")?
                    .parse()
                    .ok()
            })
            .ok_or_else(|| {
                Error::checkpoint(
                    path,
                    "not a model checkpoint (expected RUN/checkpoint/model-E.bpk or a run \
                     folder)",
                )
            })?;
        let run = path
            .parent()
            .and_then(Path::parent)
            .map(Path::to_path_buf)
            .unwrap_or_default();
        (run, epoch)
    } else {
        return Err(Error::checkpoint(
            path,
            "no such checkpoint (give a run folder or RUN/checkpoint/model-E.bpk)",
        ));
    };
    let config = run.join("config.toml");
    let cfg = Config::load(&config).with_context(|| {
        format!(
            "{}: the run's config.toml holds the model's settings",
            path.display()
        )
    })?;
    Ok(Resolved::new(&run, epoch, &cfg))
}

/// Held while a module's initial weights are drawn (see [`trainee`]).
static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The trainee as a fresh module (weights initialised on `device`, from `seed` when given),
/// or the invalid field.
///
/// The backend's generator, which draws the initial weights, is one per process: two
/// trainings or loads at once in one process (tests run in threads; a training loads its best
/// checkpoint at its end) would interleave their seeding and draws, and a training would start
/// from other weights. Seeding and drawing happen here under one lock, so a seeded module's
/// weights depend on its seed alone.
pub fn trainee(
    model: &FitConfig,
    loss: &LossConfig,
    validation: Validation,
    device: &Device,
    seed: Option<u64>,
) -> Result<Trainee, fit_model::ConfigError> {
    let _init = INIT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(seed) = seed {
        device.seed(seed);
    }
    Ok(Trainee {
        fit: model.try_init(device)?,
        loss: loss.clone(),
        validation,
    })
}

/// An untrained model of `config` on `device` (weights to be loaded into it).
pub fn fresh_model(config: &FitConfig, device: &Device) -> Result<Model> {
    let t = trainee(
        config,
        &LossConfig::default(),
        Validation::default(),
        device,
        None,
    )?;
    Ok(t.fit)
}

/// Loads a resolved checkpoint's weights onto `device`.
pub fn load(resolved: &Resolved, device: &Device) -> Result<Model> {
    let path = &resolved.model_file;
    let record = ModuleRecord::load(path)
        .map_err(|e| Error::checkpoint(path, format!("cannot read weights: {e:?}")))?;
    let t = trainee(
        &resolved.model,
        &LossConfig::default(),
        Validation::default(),
        device,
        None,
    )
    .map_err(|e| Error::config(resolved.run.join("config.toml"), e))?;
    let t = t.try_load_record(record).map_err(|e| {
        Error::checkpoint(
            path,
            format!(
                "the weights do not fit the model in {}: {e:?}",
                resolved.run.join("config.toml").display()
            ),
        )
    })?;
    Ok(t.fit)
}

/// Checks that the records of `epoch` read and fit `config`'s model, so resuming fails with a
/// message instead of burn-train's panic.
pub fn check_resumable(run: &Path, epoch: usize, config: &Config, device: &Device) -> Result<()> {
    load(&Resolved::new(run, epoch, config), device)?;
    for kind in ["optim", "scheduler"] {
        let path = file(run, kind, epoch);
        std::fs::metadata(&path)
            .with_context(|| format!("{}: cannot resume without it", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::metrics::Summary;
    use crate::train::run_log::{EpochRow, write_rows};

    fn row(epoch: usize, ma: f64, pa: f64) -> EpochRow {
        EpochRow {
            epoch,
            loss: Default::default(),
            val: Summary {
                samples: 300,
                ma,
                pa,
                ..Default::default()
            },
            seconds: 1.0,
            pa_by_class: vec![],
        }
    }

    /// Validation MA that has saturated does not pin the best epoch to its first maximum:
    /// the mean of MA and PA picks the later, better-placing epoch; with MA unmeasured
    /// (parts known) PA alone decides; ties go to the earliest.
    #[test]
    fn best_epoch_is_chosen_by_ma_and_pa_together() {
        let tmp = tempfile::tempdir().unwrap();
        let run = tmp.path();
        std::fs::create_dir_all(dir(run)).unwrap();
        for e in [1, 2, 3] {
            std::fs::write(file(run, "model", e), b"").unwrap();
        }
        let csv = run.join("metrics.csv");
        write_rows(
            &csv,
            &[row(1, 0.99, 0.77), row(2, 0.98, 0.84), row(3, 0.99, 0.80)],
        )
        .unwrap();
        assert_eq!(best(run), Some(2));
        let nan = f64::NAN;
        write_rows(
            &csv,
            &[row(1, nan, 0.5), row(2, nan, 0.7), row(3, nan, 0.7)],
        )
        .unwrap();
        assert_eq!(best(run), Some(2));
    }
}
