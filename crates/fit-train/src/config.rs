//! Configuration files (TOML). Parsed with serde: unknown keys are rejected with their name,
//! every field has an explicit default (the paper's settings where it gives them).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use fit_data::toolkit::ToolkitKind;
use fit_model::{FitConfig, LossConfig};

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
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Missing parts per training assembly are drawn uniformly from 1..=k_max.
    pub k_max: usize,
    /// Training-toolkit parts drawn from the other assemblies of the batch (paper: m2 = 20).
    pub negatives: usize,
    /// Seed of initialisation, shuffling, sampling and dropout.
    pub seed: u64,
    /// At most this many validation samples (k = 1, original toolkit) per epoch; 0 = all.
    pub val_samples: usize,
    /// Use at most this many training shapes; 0 = all.
    pub max_train_shapes: usize,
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

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            out: PathBuf::from("runs/fit"),
            epochs: 500,
            batch_size: 64,
            learning_rate: 1.5e-4,
            lr_schedule: LrSchedule::Constant,
            weight_decay: 1e-4,
            k_max: 5,
            negatives: 20,
            seed: 0,
            val_samples: 500,
            max_train_shapes: 0,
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
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig { ks: vec![1, 2, 3, 5], toolkits: vec!["original".into(), "blended".into()], seed: 0, batch_size: 32 }
    }
}

impl EvalConfig {
    /// The toolkit kinds, checked.
    pub fn toolkit_kinds(&self) -> Result<Vec<ToolkitKind>, String> {
        self.toolkits.iter().map(|t| t.parse::<ToolkitKind>().map_err(|e| format!("eval.toolkits: {e}"))).collect()
    }
}

impl Config {
    /// Parses TOML text; `origin` names the file in errors.
    pub fn parse(text: &str, origin: &Path) -> anyhow::Result<Config> {
        let config: Config = toml::from_str(text).map_err(|e| anyhow::anyhow!("{}: {}", origin.display(), e.to_string().trim_end()))?;
        config.validate().map_err(|e| anyhow::anyhow!("{}: {e}", origin.display()))?;
        Ok(config)
    }

    /// Reads and parses a config file.
    pub fn load(path: &Path) -> anyhow::Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        Self::parse(&text, path)
    }

    /// Checks values serde cannot.
    pub fn validate(&self) -> Result<(), String> {
        self.model.validate()?;
        let t = &self.train;
        if t.batch_size == 0 || t.epochs == 0 || t.k_max == 0 {
            return Err("train.batch_size, train.epochs and train.k_max must be positive".into());
        }
        if t.learning_rate.is_nan() || t.learning_rate <= 0.0 {
            return Err(format!("train.learning_rate must be positive, got {}", t.learning_rate));
        }
        if self.eval.ks.is_empty() || self.eval.ks.contains(&0) || self.eval.batch_size == 0 {
            return Err("eval.ks must be non-empty positive numbers and eval.batch_size positive".into());
        }
        self.eval.toolkit_kinds()?;
        let l = &self.loss;
        if [l.classification, l.translation, l.rotation, l.shape, l.symmetry].iter().any(|w| w.is_nan() || *w < 0.0) {
            return Err("loss weights must be non-negative".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_are_rejected_by_name() {
        let err = Config::parse("[data]\nprep = \"x\"\n[train]\nepochs = 3\nlearnig_rate = 1.0\n", Path::new("c.toml")).unwrap_err().to_string();
        assert!(err.contains("c.toml") && err.contains("learnig_rate"), "{err}");
        let err = Config::parse("[data]\nprep = \"x\"\n[model]\nheads = 7\n", Path::new("c.toml")).unwrap_err().to_string();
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
