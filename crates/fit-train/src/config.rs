//! Configuration files (TOML). Parsed with serde: unknown keys are rejected with their name,
//! every field has an explicit default (the paper's settings where it gives them).

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

use burn::lr_scheduler::LrSchedulerConfig;
use burn::lr_scheduler::cosine::CosineAnnealingLrSchedulerConfig;
use burn::lr_scheduler::linear::LinearLrSchedulerConfig;
use burn::lr_scheduler::module_lr_scheduler::ModuleLrScheduler;
use burn::lr_scheduler::sequential::SequentialLrSchedulerConfig;
use serde::{Deserialize, Serialize};

use fit_data::toolkit::ToolkitKind;
use fit_model::{FitConfig, LossConfig};

/// A config value that cannot be used: its key and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {problem}")]
pub struct InvalidValue {
    /// The dotted key (`train.batch_size`), or the keys that conflict.
    pub key: String,
    /// What is wrong, with the value.
    pub problem: String,
}

/// [`InvalidValue`] of `key`.
pub(crate) fn invalid(key: &str, problem: impl Into<String>) -> InvalidValue {
    InvalidValue {
        key: key.to_string(),
        problem: problem.into(),
    }
}

/// A whole configuration file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Where the prepared data is.
    pub data: DataConfig,
    /// Model hyper-parameters.
    #[serde(default)]
    pub model: FitConfig,
    /// Loss weights and switches.
    #[serde(default)]
    pub loss: LossConfig,
    /// Training settings.
    #[serde(default)]
    pub train: TrainConfig,
    /// Evaluation settings.
    #[serde(default)]
    pub eval: EvalConfig,
}

/// `[data]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// Prepared folder (output of `fit-data prepare`), relative to the working directory.
    pub prep: PathBuf,
}

/// `[train]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Output folder: checkpoints, `metrics.csv`, the config used.
    pub out: PathBuf,
    /// Epochs (paper: 500).
    pub epochs: usize,
    /// Assemblies per batch (paper: 64).
    pub batch_size: usize,
    /// AdamW learning rate (paper: 1.5e-4).
    pub learning_rate: f64,
    /// Learning-rate schedule: `constant` (the paper) or `cosine` (annealed to 0 over the run).
    pub lr_schedule: LrSchedule,
    /// Linear warm-up from 0 to `learning_rate` over this many optimiser steps (0: none, the
    /// paper).
    pub warmup_steps: usize,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Missing parts per training assembly are drawn uniformly from 1..=k_max.
    pub k_max: usize,
    /// Training-toolkit parts drawn from the other assemblies of the batch (paper: m2 = 20).
    pub negatives: usize,
    /// Missing parts drawn uniformly over the parts (`parts`, the paper), class-balanced
    /// (`classes`: a geometric class first, then one of its parts) or either, per sample, with
    /// probability ½ (`mixed`).
    pub missing: fit_data::toolkit::MissingDraw,
    /// The foreign parts pooled over the batch's other assemblies (`batch`, the paper) or
    /// taken from one of them per sample (`one_shape`, as the blended test toolkit does).
    pub negative_source: fit_data::toolkit::NegativeSource,
    /// The share of training samples whose toolkit has no foreign parts, as the original test
    /// toolkit (10 candidates) has none (0, the paper: every training toolkit has
    /// 10 + `negatives`).
    pub no_negatives_share: f64,
    /// The share of training samples (among those with foreign parts) whose toolkit has no
    /// copies of the given parts, as a user's box of loose parts has none (0, the paper:
    /// every training toolkit holds `10 − k` of them).
    pub no_copies_share: f64,
    /// Draw no toolkit part twice (each pool gives at most its size), as a real box holds each
    /// part once; false, the paper: pools smaller than asked are drawn again, and the right
    /// part is then often the one candidate that appears once.
    pub distinct_parts: bool,
    /// The frame training and validation samples are shown in: `shape` (the prepared frame,
    /// the complete shape's box; the paper's) or `given` (each sample re-normalised by its
    /// given parts' box, the only frame `fit-complete` can compute for a user's assembly).
    pub frame: fit_data::frame::Frame,
    /// Seed of initialisation, shuffling, sampling and dropout.
    pub seed: u64,
    /// At most this many validation samples (k = 1) per epoch and toolkit of
    /// `val_toolkits`; 0 = all.
    pub val_samples: usize,
    /// The toolkits validation samples are drawn with (`["original"]`, the default; add
    /// `"blended"` to choose the kept checkpoint on both). Validation MA, PA and CA are the
    /// means over all of them, so the kept epoch is the best on their union.
    pub val_toolkits: Vec<String>,
    /// Use at most this many training shapes; 0 = all.
    pub max_train_shapes: usize,
    /// `[train.augment]`: quarter turns about the up axis and stretches of each training
    /// sample (none by default; `fit_data::augment`).
    pub augment: fit_data::augment::Augment,
}

/// `train.lr_schedule`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LrSchedule {
    /// The same rate throughout (the paper).
    Constant,
    /// Cosine annealing from `learning_rate` to 0 over all steps of the run.
    Cosine,
}

impl TrainConfig {
    /// burn's scheduler for [`TrainConfig::learning_rate_at`] over `total` steps: a linear
    /// warm-up, then constant or cosine (burn's own schedulers, in sequence).
    pub fn scheduler(&self, total: usize) -> Result<ModuleLrScheduler, InvalidValue> {
        let lr = self.learning_rate;
        let w = self.effective_warmup();
        let after = match self.lr_schedule {
            LrSchedule::Constant => LrSchedulerConfig::Constant(lr),
            LrSchedule::Cosine => LrSchedulerConfig::Cosine(CosineAnnealingLrSchedulerConfig::new(
                lr,
                total.saturating_sub(w).max(1),
            )),
        };
        if w <= 1 {
            return match after {
                LrSchedulerConfig::Constant(lr) => Ok(lr.into()),
                LrSchedulerConfig::Cosine(c) => {
                    c.init().map_err(|e| invalid("train.lr_schedule", e))
                }
                _ => unreachable!("constant or cosine"),
            };
        }
        // Burn's linear scheduler gives `initial + (s − 1)·(final − initial)/n` at step s, so
        // (lr/w → lr over w − 1) is `s·lr/w` for s = 1..=w.
        let warm = LinearLrSchedulerConfig::new(lr / w as f64, lr, w - 1);
        SequentialLrSchedulerConfig::new(vec![LrSchedulerConfig::Linear(warm), after], vec![w])
            .init()
            .map_err(|e| invalid("train.lr_schedule / train.warmup_steps", e))
    }

    /// Warm-up steps in effect: a warm-up of one step is the full rate at step 1, i.e. none.
    fn effective_warmup(&self) -> usize {
        if self.warmup_steps <= 1 {
            0
        } else {
            self.warmup_steps
        }
    }

    /// The learning rate of 1-based optimiser step `step` of a run of `total` steps: the
    /// linear warm-up, then the schedule (constant, or cosine from the end of the warm-up to 0
    /// at `total`).
    pub fn learning_rate_at(&self, step: usize, total: usize) -> f64 {
        let base = self.learning_rate;
        let w = self.effective_warmup();
        if step <= w {
            return base * step as f64 / w as f64;
        }
        match self.lr_schedule {
            LrSchedule::Constant => base,
            LrSchedule::Cosine => {
                // As burn's cosine scheduler: its first step is at the full rate.
                let span = total.saturating_sub(w).max(1) as f64;
                let done = (step - w - 1) as f64 / span;
                0.5 * base * (1.0 + (std::f64::consts::PI * done.min(1.0)).cos())
            }
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            out: PathBuf::from("runs/fit"),
            epochs: 500,
            batch_size: 64,
            learning_rate: 1.5e-4,
            lr_schedule: LrSchedule::Constant,
            warmup_steps: 0,
            weight_decay: 1e-4,
            k_max: 5,
            negatives: 20,
            missing: fit_data::toolkit::MissingDraw::Parts,
            negative_source: fit_data::toolkit::NegativeSource::Batch,
            no_negatives_share: 0.0,
            no_copies_share: 0.0,
            distinct_parts: false,
            frame: fit_data::frame::Frame::Shape,
            seed: 0,
            val_samples: 500,
            val_toolkits: vec!["original".into()],
            max_train_shapes: 0,
            augment: fit_data::augment::Augment::default(),
        }
    }
}

/// `[eval]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Numbers of missing parts (paper Table 1: 1, 2, 3, 5).
    pub ks: Vec<usize>,
    /// Toolkits.
    pub toolkits: Vec<String>,
    /// Seed of the combinations and toolkits.
    pub seed: u64,
    /// Samples per forward pass.
    pub batch_size: usize,
    /// The missing parts are known (paper Table 6, "pose pred"): the oracle selects, the model
    /// only places; MA is not reported, and training keeps the epoch with the best
    /// validation PA. Pair it with `loss.classification = 0` for pose-only training.
    pub known_parts: bool,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            ks: vec![1, 2, 3, 5],
            toolkits: vec!["original".into(), "blended".into()],
            seed: 0,
            batch_size: 32,
            known_parts: false,
        }
    }
}

impl TrainConfig {
    /// The validation toolkit kinds, checked: at least one, none twice.
    pub fn val_toolkit_kinds(&self) -> Result<Vec<ToolkitKind>, InvalidValue> {
        let kinds = toolkit_kinds(&self.val_toolkits, "train.val_toolkits")?;
        let mut unique = kinds.clone();
        unique.sort();
        unique.dedup();
        if kinds.is_empty() || unique.len() != kinds.len() {
            return Err(invalid(
                "train.val_toolkits",
                format!(
                    "must name each toolkit at most once and at least one, got {:?}",
                    self.val_toolkits
                ),
            ));
        }
        Ok(kinds)
    }
}

impl EvalConfig {
    /// The toolkit kinds, checked.
    pub fn toolkit_kinds(&self) -> Result<Vec<ToolkitKind>, InvalidValue> {
        toolkit_kinds(&self.toolkits, "eval.toolkits")
    }
}

/// Toolkit names parsed, an error naming `key` for the first that is not one.
fn toolkit_kinds(names: &[String], key: &str) -> Result<Vec<ToolkitKind>, InvalidValue> {
    names
        .iter()
        .map(|t| {
            t.parse::<ToolkitKind>()
                .map_err(|e| invalid(key, e.to_string()))
        })
        .collect()
}

impl Config {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &Path) -> Result<Config> {
        let config: Config = toml::from_str(text)
            .map_err(|e| Error::config(origin, e.to_string().trim_end().to_string()))?;
        config.validate().map_err(|e| Error::config(origin, e))?;
        Ok(config)
    }

    /// Parses TOML text with `KEY=VALUE` overrides applied (`fit-train --set`), and returns
    /// the effective configuration as TOML text too (what a run records as its `config.toml`).
    /// A key is a dotted path (`loss.translation`, `model.pose_concat`); a value is TOML
    /// (`0`, `false`, `[1, 2]`, `"x"`), or else taken as a string (`pose_concat=none`).
    pub fn parse_with_overrides(
        text: &str,
        origin: &Path,
        overrides: &[String],
    ) -> Result<(Config, String)> {
        if overrides.is_empty() {
            return Ok((Self::parse(text, origin)?, text.to_string()));
        }
        let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            Error::config(origin, e.to_string().trim_end().to_string())
        })?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let effective = format!(
            "# {} with --set {}\n{}",
            origin.display(),
            overrides.join(" --set "),
            toml::to_string(&table).map_err(|e| Error::config(origin, e))?
        );
        let what = format!("{} with --set {}", origin.display(), overrides.join(", "));
        Ok((Self::parse(&effective, Path::new(&what))?, effective))
    }

    /// The whole configuration as TOML, every default written out (`fit-train
    /// --print-config`): two configs that give the same text train the same way.
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| {
            Error::Invalid(invalid(
                "(the whole config)",
                format!("cannot be written as TOML: {e}"),
            ))
        })
    }

    /// Reads and parses a config file.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::config(path, e))?;
        Self::parse(&text, path)
    }

    /// Checks values serde cannot.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.model
            .validate()
            .map_err(|e| invalid("model", e.to_string()))?;
        let t = &self.train;
        for (key, v) in [
            ("train.batch_size", t.batch_size),
            ("train.epochs", t.epochs),
            ("train.k_max", t.k_max),
        ] {
            if v == 0 {
                return Err(invalid(key, "must be positive, got 0"));
            }
        }
        if t.learning_rate.is_nan() || t.learning_rate <= 0.0 {
            return Err(invalid(
                "train.learning_rate",
                format!("must be positive, got {}", t.learning_rate),
            ));
        }
        for (key, v) in [
            ("train.no_copies_share", t.no_copies_share),
            ("train.no_negatives_share", t.no_negatives_share),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(key, format!("must be in [0, 1], got {v}")));
            }
        }
        self.train.val_toolkit_kinds()?;
        t.augment
            .validate()
            .map_err(|e| invalid("train.augment", e.to_string()))?;
        if self.eval.ks.is_empty() || self.eval.ks.contains(&0) {
            return Err(invalid(
                "eval.ks",
                format!("must be non-empty positive numbers, got {:?}", self.eval.ks),
            ));
        }
        if self.eval.batch_size == 0 {
            return Err(invalid("eval.batch_size", "must be positive, got 0"));
        }
        self.eval.toolkit_kinds()?;
        let l = &self.loss;
        if [
            l.classification,
            l.translation,
            l.rotation,
            l.shape,
            l.symmetry,
            l.ranking,
            l.rotation_matrix,
        ]
        .iter()
        .any(|w| w.is_nan() || *w < 0.0)
        {
            return Err(invalid("loss", "weights must be non-negative"));
        }
        Ok(())
    }

    /// The settings that differ between `self` and `other` as `section.key: old → new`, in
    /// key order; `[eval]` is left out (it does not touch training). What `--resume` checks.
    pub fn training_changes(&self, other: &Config) -> Vec<String> {
        let (a, b) = (flat(self), flat(other));
        let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
        let shown = |v: Option<&String>| v.cloned().unwrap_or_else(|| "(absent)".into());
        keys.into_iter()
            .filter(|k| !k.starts_with("eval.") && a.get(*k) != b.get(*k))
            .map(|k| format!("{k}: {} → {}", shown(a.get(k)), shown(b.get(k))))
            .collect()
    }
}

/// A config as `section.key` → the value's TOML text.
fn flat(config: &Config) -> std::collections::BTreeMap<String, String> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut std::collections::BTreeMap<String, String>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    // A parsed config always serialises (plain data: numbers, strings, paths, enums).
    if let Ok(v) = toml::Value::try_from(config) {
        walk("", &v, &mut out);
    }
    out
}

/// Sets `key.path = value` in a TOML table (see [`Config::parse_with_overrides`]).
/// Applies one `--set KEY=VALUE` to `table`; the error names the assignment.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<()> {
    let problem = |message: String| Error::Override {
        assignment: assignment.to_string(),
        message,
    };
    let (key, value) = assignment
        .split_once('=')
        .ok_or_else(|| problem("expected KEY=VALUE".into()))?;
    let path: Vec<&str> = key.trim().split('.').collect();
    if path.iter().any(|p| p.is_empty()) {
        return Err(problem(format!("'{}' is not a dotted key", key.trim())));
    }
    let value = value.trim();
    let parsed = format!("v = {value}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let (last, parents) = path.split_last().expect("non-empty path");
    let mut at = table;
    for p in parents {
        at = at
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| problem(format!("'{p}' is not a table")))?;
    }
    at.insert(last.to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every config the repository ships parses and validates (a typo in a key, or a value out
    /// of range, would otherwise surface only when a user runs it).
    #[test]
    fn every_shipped_config_loads() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let mut names: Vec<String> = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
                names.push(path.file_stem().unwrap().to_string_lossy().into_owned());
            }
        }
        names.sort();
        for expected in [
            "chair",
            "quickstart",
            "synth-chair",
            "synth-lamp",
            "synth-table",
            "tiny",
        ] {
            assert!(
                names.iter().any(|n| n == expected),
                "configs/{expected}.toml: {names:?}"
            );
        }
        let quickstart = Config::load(&dir.join("quickstart.toml")).unwrap();
        assert!(quickstart.train.no_negatives_share > 0.0 && quickstart.train.negatives > 0);
    }

    #[test]
    fn overrides_set_dotted_keys_and_are_checked_like_the_file() {
        let base = "[data]\nprep = \"x\"\n[loss]\ntranslation = 10.0\n";
        let sets = [
            "loss.translation=0".to_string(),
            "model.pose_concat=none".into(),
            "train.out=\"runs/a b\"".into(),
            "eval.ks=[1, 2]".into(),
        ];
        let (c, text) = Config::parse_with_overrides(base, Path::new("c.toml"), &sets).unwrap();
        assert_eq!(c.loss.translation, 0.0);
        assert_eq!(c.model.pose_concat, fit_model::fit::PoseConcat::None);
        assert_eq!(c.train.out, PathBuf::from("runs/a b"));
        assert_eq!(c.eval.ks, vec![1, 2]);
        // The effective text parses to the same configuration (it becomes the run's config.toml).
        assert_eq!(Config::parse(&text, Path::new("run")).unwrap(), c);
        // Unknown keys and bad values are rejected as in a file, naming the override.
        let err =
            Config::parse_with_overrides(base, Path::new("c.toml"), &["loss.translaton=0".into()])
                .unwrap_err()
                .to_string();
        assert!(err.contains("translaton") && err.contains("--set"), "{err}");
        let err = Config::parse_with_overrides(
            base,
            Path::new("c.toml"),
            &["loss.translation=-1".into()],
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("non-negative"), "{err}");
        assert!(Config::parse_with_overrides(base, Path::new("c.toml"), &["loss".into()]).is_err());
        assert!(
            Config::parse_with_overrides(base, Path::new("c.toml"), &["data.prep.x=1".into()])
                .is_err()
        );
    }

    /// `--print-config`: every default written out, so that a setting given at its default
    /// value and the same setting left out print the same text, and the text reads back to
    /// the same configuration.
    #[test]
    fn the_printed_config_fills_in_defaults_and_reads_back() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
        let path = dir.join("quickstart.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        let plain = Config::parse(&text, &path).unwrap();
        let printed = plain.to_toml().unwrap();
        assert_eq!(
            Config::parse(&printed, Path::new("printed")).unwrap(),
            plain
        );
        assert!(printed.contains("pose_concat = \"both\""), "{printed}");
        let at_default = [
            "model.pose_concat=both".to_string(),
            "model.kind=fit".into(),
        ];
        let (same, _) = Config::parse_with_overrides(&text, &path, &at_default).unwrap();
        assert_eq!(same.to_toml().unwrap(), printed);
        let (other, _) =
            Config::parse_with_overrides(&text, &path, &["model.pose_concat=none".into()]).unwrap();
        assert_ne!(other.to_toml().unwrap(), printed);
    }

    /// What `--resume` compares: every setting but `[eval]`, named with its old and new value.
    #[test]
    fn training_changes_name_each_setting_outside_eval() {
        let base = "[data]\nprep = \"x\"\n";
        let parse = |sets: &[&str]| {
            let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            Config::parse_with_overrides(base, Path::new("c.toml"), &sets)
                .unwrap()
                .0
        };
        let a = parse(&[]);
        assert!(a.training_changes(&a).is_empty());
        assert!(
            a.training_changes(&parse(&["eval.ks=[1]", "eval.seed=3"]))
                .is_empty()
        );
        let b = parse(&[
            "loss.rotation_matrix=0.1",
            "train.missing=\"mixed\"",
            "data.prep=\"y\"",
        ]);
        assert_eq!(
            a.training_changes(&b),
            vec![
                "data.prep: \"x\" → \"y\"".to_string(),
                "loss.rotation_matrix: 0.0 → 0.1".into(),
                "train.missing: \"parts\" → \"mixed\"".into(),
            ]
        );
    }

    #[test]
    fn unknown_keys_are_rejected_by_name() {
        let err = Config::parse(
            "[data]\nprep = \"x\"\n[train]\nepochs = 3\nlearnig_rate = 1.0\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("c.toml") && err.contains("learnig_rate"),
            "{err}"
        );
        let err = Config::parse(
            "[data]\nprep = \"x\"\n[model]\nheads = 7\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("heads"), "{err}");
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = Config::parse("[data]\nprep = \"p\"\n", Path::new("c.toml")).unwrap();
        assert_eq!(c.train.learning_rate, 1.5e-4);
        assert_eq!(c.train.batch_size, 64);
        assert_eq!(c.train.epochs, 500);
        assert_eq!(c.model.encoder_layers, 3);
        assert_eq!(c.model.decoder_layers, 3);
        assert_eq!(c.eval.ks, vec![1, 2, 3, 5]);
    }
}

#[cfg(test)]
mod schedule_tests {
    use super::*;

    fn check(cfg: TrainConfig, total: usize) {
        let mut s = cfg.scheduler(total).unwrap();
        for step in 1..=total {
            let burn = s.step().base();
            let ours = cfg.learning_rate_at(step, total);
            assert!(
                (burn - ours).abs() < 1e-12,
                "{cfg:?} step {step}: {burn} vs {ours}"
            );
        }
    }

    #[test]
    fn learning_rate_at_is_the_scheduler_the_engine_runs() {
        for schedule in [LrSchedule::Constant, LrSchedule::Cosine] {
            for warmup_steps in [0, 1, 2, 7] {
                check(
                    TrainConfig {
                        learning_rate: 1e-3,
                        lr_schedule: schedule,
                        warmup_steps,
                        ..TrainConfig::default()
                    },
                    30,
                );
            }
        }
    }

    #[test]
    fn warm_up_is_linear_from_zero() {
        let cfg = TrainConfig {
            learning_rate: 1e-3,
            warmup_steps: 4,
            ..TrainConfig::default()
        };
        let lrs: Vec<f64> = (1..=6).map(|s| cfg.learning_rate_at(s, 10)).collect();
        let want = [2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3];
        for (a, b) in lrs.iter().zip(want) {
            assert!((a - b).abs() < 1e-15, "{lrs:?}");
        }
    }
}
