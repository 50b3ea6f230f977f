//! FiT as burn-train sees it: the model plus the loss settings, with the training step
//! (forward, bipartite matching, weighted loss, backward) and the validation step (predict,
//! then score MA / SCD / PA / CA exactly as `fit-eval` does).

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::prelude::*;
use burn::tensor::ExecutionError;
use burn::train::metric::ItemLazy;
use burn::train::{InferenceStep, TrainOutput, TrainStep};

use fit_data::frame::Frame;
use fit_data::toolkit::ToolkitKind;
use fit_model::loss::LossTerms;
use fit_model::matcher::match_output;
use fit_model::{FitInput, LossConfig, Model, seed_dropout};

use crate::eval::metrics::SampleMetrics;
use crate::eval::{EvalRun, Placement, Predictor, Selection, predict_and_score};
use crate::train::loader::{TrainItem, ValItem};

/// The model being trained and how its loss is computed. Checkpoints store this module, so
/// their parameter names start with `fit.`.
#[derive(Module, Debug)]
pub struct Trainee {
    /// The network.
    pub fit: Model,
    /// Loss weights and matching settings.
    #[module(skip)]
    pub loss: LossConfig,
    /// How validation predicts.
    #[module(skip)]
    pub validation: Validation,
}

/// How the validation step predicts.
#[derive(Debug, Clone, Copy)]
pub struct Validation {
    /// Samples per forward pass.
    pub batch: usize,
    /// The missing parts are known (`eval.known_parts`, the pose-only setting).
    pub known_parts: bool,
    /// The frame the model sees the samples in (`train.frame`, as in training).
    pub frame: Frame,
}

impl Default for Validation {
    fn default() -> Self {
        Validation {
            batch: 1,
            known_parts: false,
            frame: Frame::Shape,
        }
    }
}

/// What one training step reports.
#[derive(Debug, Clone, Default)]
pub struct TrainStepOutput {
    /// Loss terms of this step (this device's share).
    pub terms: LossTerms,
    /// Assemblies in this step (this device's share).
    pub assemblies: usize,
}

/// What one validation step reports: each sample's metrics, and for a sample with one
/// missing part that part's semantic class (an index into the manifest's `classes`).
#[derive(Debug, Clone, Default)]
pub struct ValStepOutput {
    /// One entry per validation sample.
    pub metrics: Vec<SampleMetrics>,
    /// One entry per validation sample: the missing part's class when k = 1.
    pub classes: Vec<Option<i64>>,
}

impl ItemLazy for TrainStepOutput {
    fn sync(self) -> Result<Self, ExecutionError> {
        Ok(self)
    }
}

impl ItemLazy for ValStepOutput {
    fn sync(self) -> Result<Self, ExecutionError> {
        Ok(self)
    }
}

impl Trainee {
    fn device(&self) -> Device {
        self.fit.devices().into_iter().next().unwrap_or_default()
    }
}

impl TrainStep for Trainee {
    type Input = TrainItem;
    type Output = TrainStepOutput;

    fn step(&self, item: TrainItem) -> TrainOutput<TrainStepOutput> {
        let Some(batch) = item.batch else {
            // This device's share of a small last batch is empty: no gradients.
            return TrainOutput {
                grads: GradientsParams::new(),
                item: TrainStepOutput::default(),
            };
        };
        let device = self.device();
        // The step's dropout masks come from this thread's generator (`fit_model::dropout`),
        // not the backend's one per process: the workers of a data-parallel CPU run
        // (`--devices cpu:0,cpu:1`) step at once and each still draws exactly its own seed's.
        seed_dropout(item.dropout_seed);
        let output = self.fit.forward(&FitInput::from_batch(&batch, &device));
        let matches = match_output(&batch, &output, self.loss.match_points);
        let loss = self.loss.forward(&output, &batch, &matches);
        let out = TrainStepOutput {
            terms: loss.terms,
            assemblies: batch.size,
        };
        if !loss.terms.total.is_finite() {
            // Stop before any weight sees this step; burn-train writes no checkpoint for an
            // interrupted epoch, so the last good one stays.
            item.interrupter.stop(Some(&format!(
                "non-finite loss at epoch {}, batch {} ({:?})",
                item.epoch,
                item.index + 1,
                loss.terms
            )));
            return TrainOutput {
                grads: GradientsParams::new(),
                item: out,
            };
        }
        let grads = (loss.total * item.weight).backward();
        TrainOutput::new(self, grads, out)
    }
}

impl InferenceStep for Trainee {
    type Input = ValItem;
    type Output = ValStepOutput;

    fn step(&self, item: ValItem) -> ValStepOutput {
        let device = self.device();
        let run = EvalRun {
            seed: 0,
            batch_size: self.validation.batch,
            limit: 0,
            known_parts: self.validation.known_parts,
            frame: self.validation.frame,
            placement: Placement::Model,
            selection: Selection::Model,
        };
        let records = predict_and_score(
            &Predictor::Model(&self.fit, &device),
            &item.shapes,
            &item.samples,
            // Only the records' label: the metrics do not depend on it, and validation
            // samples may come from either toolkit (`train.val_toolkits`).
            ToolkitKind::Original,
            &run,
        );
        let classes = item
            .samples
            .iter()
            .map(|s| match s.missing[..] {
                [part] => item.shapes[s.shape].part_ids.get(part).copied(),
                _ => None,
            })
            .collect();
        ValStepOutput {
            metrics: records.into_iter().map(|r| r.metrics).collect(),
            classes,
        }
    }
}
