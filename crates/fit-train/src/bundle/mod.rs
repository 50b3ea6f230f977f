//! Model folders: a trained model with everything `fit-complete` needs to use it, and a card
//! that says what it is.
//!
//! A model folder (`models/chair/`, or any folder `fit-train export` wrote) holds
//!
//! | file | what |
//! |---|---|
//! | `model.safetensors` | the weights (burn-store's safetensors; tensor names are the module paths) |
//! | `card.json` | the card: format version, recipe, code commit, generator, seed, frame, preparation settings, model settings, `--k auto` threshold, figures, licence |
//! | `config.toml` | the training run's effective config (what `fit-train --config` reproduces it with) |
//! | `README.md` | the card for people, written from `card.json` |
//!
//! Why safetensors and not burn's own recorder (the `.bpk` checkpoints): it is the format other
//! tools open (`safetensors.numpy.load_file` in Python reads every tensor by its module path),
//! it holds the weights only (no optimiser state), and it is one flat file that loading checks
//! tensor by tensor: a missing or unexpected tensor is an error naming it.
//!
//! [`find`] resolves `--model NAME|PATH`: a folder path, else `NAME` under each folder of
//! `FIT_MODELS` (`:`-separated), then `share/fit-rs/models` beside an installed binary's
//! `bin/`, then the `models/` folder of the source checkout the binary was built from.

mod export;

use std::path::{Path, PathBuf};

use burn::prelude::Device;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::eval::calibration::Calibration;
use crate::eval::tables::Row;
use fit_data::frame::Frame;
use fit_data::prepared::PrepareSettings;
use fit_model::{FitConfig, Model};

pub(crate) use export::civil_date;
pub use export::{ExportPlan, export};

/// Version of the model-folder layout and card; [`load`] refuses any other.
pub const FORMAT_VERSION: u32 = 1;

/// The weights' file name in a model folder.
pub const WEIGHTS: &str = "model.safetensors";
/// The card's file name.
pub const CARD: &str = "card.json";

/// The environment variable naming folders that hold model folders.
pub const MODELS_ENV: &str = "FIT_MODELS";

/// A model card (`card.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Card {
    /// [`FORMAT_VERSION`] of the folder that holds it.
    pub format_version: u32,
    /// Short name (`chair`), what `--model` takes.
    pub name: String,
    /// The category it was trained on (the prepared data's).
    pub category: String,
    /// The recipe: the config file it was trained with (`configs/v2-chair.toml`).
    pub recipe: String,
    /// The code commit the export ran at.
    pub commit: String,
    /// UTC date of the export (`YYYY-MM-DD`).
    pub date: String,
    /// The machine the figures were measured on.
    pub machine: String,
    /// The procedural generator of the training data (`v1`, `v2`).
    pub generator: String,
    /// The training seed of these weights.
    pub seed: u64,
    /// The checkpoint epoch (the run's best on validation).
    pub epoch: usize,
    /// The frame it was trained in: `fit-complete` normalises by the given parts (`given`).
    pub frame: Frame,
    /// How parts are sampled and canonicalised (points per part and the rest), as in training.
    pub prepare: PrepareSettings,
    /// The model's settings.
    pub model: FitConfig,
    /// The `--k auto` threshold, calibrated on the validation split (box toolkit, k = 1..3).
    pub calibration: Option<Calibration>,
    /// How often that threshold adds exactly the missing count on the test split.
    pub k_auto_test: Option<CountCheck>,
    /// Figures measured on the exported weights.
    pub figures: Vec<FigureSet>,
    /// Licence of the weights.
    pub licence: String,
}

/// `--k auto` checked on held-out samples.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CountCheck {
    /// The share of samples given exactly their missing count.
    pub share: f64,
    /// Samples (k = 1, 2, 3 in equal numbers, where the shapes allow).
    pub samples: usize,
    /// Their split.
    pub split: String,
    /// Their toolkit.
    pub toolkit: String,
}

/// One evaluation of the exported weights.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSet {
    /// What it was measured on.
    pub set: String,
    /// The command that measured it.
    pub command: String,
    /// Table 1's rows (`fit-eval`'s `table1-*.json`).
    pub rows: Vec<Row>,
}

/// A loaded model folder.
pub struct Bundle {
    /// Where it was read from.
    pub dir: PathBuf,
    /// Its card.
    pub card: Card,
    /// The weights on the requested device.
    pub model: Model,
}

/// Reads `DIR/card.json`, checking its format version.
pub fn read_card(dir: &Path) -> Result<Card> {
    let path = dir.join(CARD);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        Error::checkpoint(
            &path,
            format!("{e} (a model folder holds {CARD} and {WEIGHTS})"),
        )
    })?;
    #[derive(Deserialize)]
    struct Version {
        format_version: u32,
    }
    let version: Version = serde_json::from_str(&text)
        .map_err(|e| Error::checkpoint(&path, format!("not a model card: {e}")))?;
    if version.format_version != FORMAT_VERSION {
        return Err(Error::checkpoint(
            &path,
            format!(
                "model folder format {} (this fit-complete reads format {FORMAT_VERSION}; \
             export the model again with this version's `fit-train export`)",
                version.format_version
            ),
        ));
    }
    serde_json::from_str(&text)
        .map_err(|e| Error::checkpoint(&path, format!("not a model card: {e}")))
}

/// The model folder `--model` names (see the module docs for the search order).
pub fn find(name: &str) -> Result<PathBuf> {
    let as_path = Path::new(name);
    if as_path.join(CARD).is_file() {
        return Ok(as_path.to_path_buf());
    }
    if as_path.components().count() > 1 || as_path.is_dir() {
        return Err(Error::checkpoint(
            as_path,
            format!("not a model folder (no {CARD})"),
        ));
    }
    let roots = search_roots();
    for root in &roots {
        let dir = root.join(name);
        if dir.join(CARD).is_file() {
            return Ok(dir);
        }
    }
    Err(Error::ModelNotFound {
        name: name.to_string(),
        looked: roots,
    })
}

/// The folders [`find`] looks in, in order.
pub fn search_roots() -> Vec<PathBuf> {
    let mut roots: Vec<PathBuf> = std::env::var_os(MODELS_ENV)
        .map(|v| std::env::split_paths(&v).collect())
        .unwrap_or_default();
    if let Some(bin) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        roots.push(bin.join("../share/fit-rs/models"));
    }
    // The checkout this binary was built from (crates/fit-train → the workspace root).
    roots.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models"));
    roots
        .into_iter()
        .filter(|r| r.is_dir())
        .map(|r| r.canonicalize().unwrap_or(r))
        .collect()
}

/// Writes `model`'s weights to `path` as safetensors, the header's keys sorted.
pub fn save_weights(model: &Model, path: &Path) -> Result<()> {
    let mut store = SafetensorsStore::from_file(path)
        .metadata("fit_rs_format_version", FORMAT_VERSION.to_string());
    model
        .save_into(&mut store)
        .map_err(|e| Error::checkpoint(path, format!("cannot write weights: {e}")))?;
    sort_header(path)
}

/// Rewrites a safetensors file's JSON header with its keys (and its metadata's keys) sorted.
/// burn-store writes the metadata in a hash map's order, which changes from process to
/// process: one checkpoint exported twice gave two files that differ in four header bytes,
/// and a committed model a new 5.4 MB blob for nothing. Tensor offsets count from the end of
/// the header, so only the header changes; it is padded with spaces to a multiple of 8 bytes,
/// as the format allows.
fn sort_header(path: &Path) -> Result<()> {
    use std::collections::BTreeMap;
    let bad = |what: String| Error::checkpoint(path, what);
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read weights back: {e}")))?;
    let n = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .filter(|&n| 8 + n <= bytes.len())
        .ok_or_else(|| bad("not a safetensors file (no header)".into()))?;
    let mut header: BTreeMap<String, serde_json::Value> = serde_json::from_slice(&bytes[8..8 + n])
        .map_err(|e| bad(format!("safetensors header: {e}")))?;
    if let Some(meta) = header.get_mut("__metadata__") {
        let sorted: BTreeMap<String, serde_json::Value> = serde_json::from_value(meta.clone())
            .map_err(|e| bad(format!("safetensors metadata: {e}")))?;
        *meta = serde_json::to_value(sorted).expect("a map of JSON values serialises");
    }
    let mut text = serde_json::to_vec(&header).expect("a map of JSON values serialises");
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    fit_data::io::write_atomic(path, |w| {
        w.write_all(&(text.len() as u64).to_le_bytes())?;
        w.write_all(&text)?;
        w.write_all(&bytes[8 + n..])
    })
    .map_err(|e| bad(format!("cannot write weights: {e}")))
}

/// A model of `config` on `device` with the weights of `path`; every tensor of the model
/// must be in the file and every tensor of the file in the model.
pub fn load_weights(config: &FitConfig, path: &Path, device: &Device) -> Result<Model> {
    let mut model = crate::train::checkpoint::fresh_model(config, device)?;
    let mut store = SafetensorsStore::from_file(path);
    let applied = model
        .load_from(&mut store)
        .map_err(|e| Error::checkpoint(path, format!("cannot read weights: {e}")))?;
    let problem = if let Some(e) = applied.errors.first() {
        Some(format!("{e:?}"))
    } else if let Some((p, _)) = applied.missing.first() {
        Some(format!(
            "{} tensor(s) of the model missing, first {p}",
            applied.missing.len()
        ))
    } else {
        applied.unused.first().map(|p| {
            format!(
                "{} tensor(s) not in the model, first {p}",
                applied.unused.len()
            )
        })
    };
    match problem {
        Some(p) => Err(Error::checkpoint(
            path,
            format!("the weights do not fit the card's model: {p}"),
        )),
        None => Ok(model),
    }
}

/// Loads a model folder onto `device`.
pub fn load(dir: &Path, device: &Device) -> Result<Bundle> {
    let card = read_card(dir)?;
    let model = load_weights(&card.model, &dir.join(WEIGHTS), device)?;
    Ok(Bundle {
        dir: dir.to_path_buf(),
        card,
        model,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_weights_give_the_same_file() {
        // Two saves of one model (two stores, each with its own hash map order) must be equal
        // byte for byte, and load back.
        let device = Device::flex();
        let config = FitConfig::default();
        let model = crate::train::checkpoint::fresh_model(&config, &device).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let files: Vec<Vec<u8>> = (0..3)
            .map(|i| {
                let path = dir.path().join(format!("w{i}.safetensors"));
                save_weights(&model, &path).unwrap();
                std::fs::read(&path).unwrap()
            })
            .collect();
        assert!(files.windows(2).all(|w| w[0] == w[1]), "exports differ");
        let n = u64::from_le_bytes(files[0][..8].try_into().unwrap()) as usize;
        assert!(n.is_multiple_of(8));
        let header = std::str::from_utf8(&files[0][8..8 + n]).unwrap();
        assert!(header.starts_with("{\"__metadata__\":{\"fit_rs_format_version\":\"1\""));
        load_weights(&config, &dir.path().join("w0.safetensors"), &device).unwrap();
    }
}
