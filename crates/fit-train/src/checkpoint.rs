//! Checkpoints: `DIR/{model.bpk, optim.bpk, state.json}` (Burn's burnpack records for the
//! weights and the AdamW state, JSON for the progress and the model configuration). A
//! checkpoint folder is written next to its final place and swapped in by renames, so a killed
//! run leaves either the previous or the new checkpoint, never a half-written one.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::prelude::Device;
use burn::store::ModuleRecord;
use serde::{Deserialize, Serialize};

use fit_model::{Fit, FitConfig};

/// Progress saved with a checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Last completed epoch (1-based).
    pub epoch: usize,
    /// Best validation (MA, PA) so far and its epoch.
    pub best: Option<(f64, f64, usize)>,
    /// The model's configuration, so a checkpoint is usable on its own.
    pub model: FitConfig,
    /// k-auto threshold calibrated on validation scores, when known.
    #[serde(default)]
    pub score_threshold: Option<f64>,
}

/// Writes a checkpoint folder atomically (optimiser state optional).
pub fn save(dir: &Path, model: &Fit, optim: Option<&ModuleOptimizer>, state: &State) -> Result<()> {
    let parent = dir.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "ckpt".into());
    let tmp = parent.join(format!(".tmp-{name}"));
    let old = parent.join(format!(".old-{name}"));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    model.clone().into_record().save(tmp.join("model.bpk")).map_err(|e| anyhow::anyhow!("{}: {e:?}", tmp.join("model.bpk").display()))?;
    if let Some(o) = optim {
        o.save(tmp.join("optim.bpk")).map_err(|e| anyhow::anyhow!("{}: {e:?}", tmp.join("optim.bpk").display()))?;
    }
    fit_data::io::write_json(&tmp.join("state.json"), state)?;
    let _ = std::fs::remove_dir_all(&old);
    if dir.exists() {
        std::fs::rename(dir, &old).with_context(|| format!("moving {} aside", dir.display()))?;
    }
    std::fs::rename(&tmp, dir).with_context(|| format!("renaming {} to {}", tmp.display(), dir.display()))?;
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}

/// The folder to read: `dir`, or the previous copy if a swap was interrupted.
fn existing(dir: &Path) -> Option<PathBuf> {
    if dir.join("state.json").is_file() {
        return Some(dir.to_path_buf());
    }
    let name = dir.file_name()?.to_string_lossy().into_owned();
    let old = dir.parent()?.join(format!(".old-{name}"));
    old.join("state.json").is_file().then_some(old)
}

/// Whether a checkpoint exists at `dir`.
pub fn exists(dir: &Path) -> bool {
    existing(dir).is_some()
}

/// Loads a checkpoint's state and model onto `device`.
pub fn load_model(dir: &Path, device: &Device) -> Result<(Fit, State)> {
    let dir = existing(dir).ok_or_else(|| anyhow::anyhow!("{}: no checkpoint here (expected state.json and model.bpk)", dir.display()))?;
    let state: State = fit_data::io::read_json(&dir.join("state.json"))?;
    state.model.validate().map_err(|e| anyhow::anyhow!("{}: {e}", dir.join("state.json").display()))?;
    let path = dir.join("model.bpk");
    let record = ModuleRecord::load(&path).map_err(|e| anyhow::anyhow!("{}: cannot read weights: {e:?}", path.display()))?;
    let model = state.model.init(device).try_load_record(record).map_err(|e| anyhow::anyhow!("{}: weights do not fit the model in state.json: {e:?}", path.display()))?;
    Ok((model, state))
}

/// Loads the optimiser state saved beside a model.
pub fn load_optimizer(dir: &Path, optim: ModuleOptimizer) -> Result<ModuleOptimizer> {
    let dir = existing(dir).ok_or_else(|| anyhow::anyhow!("{}: no checkpoint here", dir.display()))?;
    let path = dir.join("optim.bpk");
    optim.load(&path).map_err(|e| anyhow::anyhow!("{}: cannot read optimiser state: {e:?}", path.display()))
}
