//! `--k auto`: how many parts are missing, read off the scores. The threshold is calibrated on
//! the validation split over k = 1, 2, 3 missing parts with the box toolkit (the missing parts
//! and parts of another assembly, no copies of the given parts: what a user's box holds): the
//! score cut that most often leaves exactly k candidates above it. The samples are shown in the
//! given parts' frame, the one `fit-complete` computes for a user's assembly, whatever frame
//! the run trained in. `fit-train` stores it as `RUN/calibration.json` beside the checkpoints;
//! `fit-train export` calibrates again and measures the share of test samples it counts right.

use std::path::{Path, PathBuf};

use crate::error::{Result, ResultExt};
use burn::prelude::Device;
use serde::{Deserialize, Serialize};

use fit_data::prepared::PreparedShape;
use fit_data::toolkit::ToolkitKind;
use fit_model::Model;

use crate::eval::{
    Predictor, Selection, limited_samples, predict_in, select_by_slots, slot_assembly,
};

/// A calibrated threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Candidates scoring above it are taken.
    pub threshold: f64,
    /// Share of validation samples where that gives exactly the right count.
    pub count_accuracy: f64,
    /// Validation samples used.
    pub samples: usize,
    /// The missing-part counts calibrated over.
    pub ks: Vec<usize>,
    /// The checkpoint epoch it was calibrated with.
    pub epoch: usize,
    /// The toolkit of the calibration samples (`original` for files written before it was
    /// recorded).
    #[serde(default = "original")]
    pub toolkit: String,
    /// The scores it was calibrated on: the model's, or with the slot bonus of
    /// `--select slots` (`model` for files written before it was recorded). `fit-complete`
    /// counts on the same scores.
    #[serde(default)]
    pub selection: Selection,
}

fn original() -> String {
    "original".into()
}

/// `RUN/calibration.json`.
pub fn path(run: &Path) -> PathBuf {
    run.join("calibration.json")
}

/// The threshold maximising the share of samples `(scores, k)` with exactly k scores above it,
/// searched over the midpoints between consecutive distinct scores (ties to the lowest cut).
/// Returns `(threshold, share)`.
pub(crate) fn best_threshold(samples: &[(Vec<f32>, usize)]) -> (f64, f64) {
    let mut cuts: Vec<f64> = samples
        .iter()
        .flat_map(|(s, _)| s.iter().map(|&v| f64::from(v)))
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut candidates: Vec<f64> = cuts.windows(2).map(|w| (w[0] + w[1]) / 2.0).collect();
    candidates.push(0.5);
    candidates.sort_by(f64::total_cmp);
    let share = |t: f64| {
        samples
            .iter()
            .filter(|(s, k)| s.iter().filter(|&&v| f64::from(v) > t).count() == *k)
            .count() as f64
            / samples.len().max(1) as f64
    };
    let mut best = (0.5, share(0.5));
    for t in candidates {
        let a = share(t);
        if a > best.1 {
            best = (t, a);
        }
    }
    best
}

/// What a calibration evaluates: which counts, which samples, which checkpoint.
#[derive(Debug, Clone, Copy)]
pub struct CalibrationRun {
    /// Counts 1..=k_max are calibrated (at most 3).
    pub k_max: usize,
    /// Seed of the validation samples.
    pub seed: u64,
    /// At most this many samples over all counts.
    pub limit: usize,
    /// Samples per forward pass.
    pub batch_size: usize,
    /// The checkpoint's epoch (recorded).
    pub epoch: usize,
    /// The toolkit the samples are drawn with.
    pub toolkit: ToolkitKind,
    /// The scores counted on: the model's, or with the slot bonus ([`select_by_slots`]).
    pub selection: Selection,
}

/// Each sample's scores and its count k, for counts 1..=k_max (at most 3), shown in the given
/// parts' frame.
fn scored(
    model: &Model,
    device: &Device,
    shapes: &[PreparedShape],
    run: &CalibrationRun,
) -> (Vec<usize>, Vec<(Vec<f32>, usize)>) {
    let ks: Vec<usize> = (1..=run.k_max.clamp(1, 3)).collect();
    let mut scored = Vec::new();
    for &k in &ks {
        let eligible: Vec<PreparedShape> = shapes
            .iter()
            .filter(|s| s.num_parts() > k)
            .cloned()
            .collect();
        let samples = limited_samples(
            &eligible,
            k,
            run.toolkit,
            run.seed,
            run.limit.div_ceil(ks.len()),
        );
        let preds = predict_in(
            fit_data::frame::Frame::Given,
            &Predictor::Model(model, device),
            &eligible,
            &samples,
            run.batch_size,
        );
        scored.extend(
            preds
                .into_iter()
                .zip(&samples)
                .map(|((mut scores, _), sample)| {
                    if run.selection == Selection::Slots {
                        let assembly = slot_assembly(&eligible, sample);
                        select_by_slots(&assembly, &eligible, sample, &mut scores);
                    }
                    (scores, k)
                }),
        );
    }
    (ks, scored)
}

/// Calibrates `model` on validation shapes.
pub fn calibrate(
    model: &Model,
    device: &Device,
    shapes: &[PreparedShape],
    run: CalibrationRun,
) -> Calibration {
    let (ks, scored) = scored(model, device, shapes, &run);
    let (threshold, count_accuracy) = best_threshold(&scored);
    Calibration {
        threshold,
        count_accuracy,
        samples: scored.len(),
        ks,
        epoch: run.epoch,
        toolkit: run.toolkit.name().into(),
        selection: run.selection,
    }
}

/// How often `--k auto` with `threshold` adds exactly the missing count on `shapes` (samples
/// drawn as `run` says), counted as fit-complete adds: the candidates above the threshold, at
/// least one. Returns `(share, samples)`.
pub fn count_accuracy(
    model: &Model,
    device: &Device,
    shapes: &[PreparedShape],
    threshold: f64,
    run: CalibrationRun,
) -> (f64, usize) {
    let (_, scored) = scored(model, device, shapes, &run);
    let right = scored
        .iter()
        .filter(|(s, k)| auto_count(s, threshold) == *k)
        .count();
    (right as f64 / scored.len().max(1) as f64, scored.len())
}

/// fit-complete's `--k auto`: the candidates scoring above `threshold`, at least one.
pub fn auto_count(scores: &[f32], threshold: f64) -> usize {
    scores
        .iter()
        .filter(|&&v| f64::from(v) > threshold)
        .count()
        .max(1)
}

/// Reads `RUN/calibration.json`.
pub fn read(run: &Path) -> Result<Calibration> {
    let p = path(run);
    fit_data::io::read_json(&p).context(
        "no calibrated threshold for --k auto (fit-train writes it when training ends); give --k N",
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_matches_a_brute_force_grid() {
        let samples = vec![
            (vec![0.9, 0.2, 0.1], 1),
            (vec![0.8, 0.7, 0.05], 2),
            (vec![0.6, 0.3, 0.2], 1),
            (vec![0.95, 0.4, 0.35], 1),
        ];
        let (t, a) = best_threshold(&samples);
        let share = |t: f64| {
            samples
                .iter()
                .filter(|(s, k)| s.iter().filter(|&&v| f64::from(v) > t).count() == *k)
                .count() as f64
                / samples.len() as f64
        };
        let grid_best = (0..=1000)
            .map(|i| share(i as f64 / 1000.0))
            .fold(0.0, f64::max);
        assert!((a - grid_best).abs() < 1e-12, "{a} vs {grid_best}");
        assert!((share(t) - a).abs() < 1e-12);
        assert_eq!(a, 1.0);
    }
}
