//! `fit-train --bench-step`: times the real FiT train step (sampling a training toolkit,
//! collating, matching, forward, all five losses, backward, AdamW) at the paper's sizes —
//! 10 given parts + 1 missing, a 30-part toolkit, 1000 points a part — and reports one JSON
//! line. `fit-train --bench-eval` does the same for evaluation (k = 1, original toolkit,
//! predictions and metrics: what `fit-eval` spends per assembly). The assemblies are random
//! clouds laid out apart as parts of an assembly are ([`shapes`]).

use std::time::{Duration, Instant};

use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use fit_data::batch::Batch;
use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::{ToolkitKind, eval_samples, training_samples};
use fit_model::matcher::match_output;
use fit_model::{FitConfig, FitInput, LossConfig, Model};

/// What the benchmark prints.
#[derive(Debug, Clone, Serialize)]
pub struct StepReport {
    /// The device, as Burn prints it.
    pub backend: String,
    /// Assemblies per step.
    pub batch: usize,
    /// Timed steps.
    pub steps: usize,
    /// Median wall time of a whole step, milliseconds.
    pub step_ms_median: f64,
    /// Median wall time of the model's forward pass plus the losses, milliseconds.
    pub forward_ms_median: f64,
    /// Peak resident memory of the process (Linux `VmHWM`), MB; `None` where unknown.
    pub peak_rss_mb: Option<f64>,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Peak resident set size in MB from `/proc/self/status`.
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Random 11-part assemblies with a few repeated classes, `points` points a part (the
/// benchmarks' data). Each part is a random slab (1 × 0.3 × 0.1) turned at random and centred
/// on its own cell of a 3 × 2 × 2 grid of spacing 1.2 with a little jitter, so that parts lie
/// apart as in a piece of furniture: the metrics' per-part trees (`fit_data::nn::PartsIndex`)
/// skip far parts, and clouds piled on one another would make every query visit every part.
pub fn shapes(count: usize, points: usize, seed: u64) -> Vec<PreparedShape> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let classes: [i64; 11] = [0, 0, 0, 0, 1, 2, 3, 3, 4, 5, 5];
    (0..count)
        .map(|s| PreparedShape {
            id: format!("bench{s}"),
            part_pcs: (0..11)
                .map(|_| {
                    (0..points)
                        .map(|_| {
                            [
                                rng.random::<f32>() - 0.5,
                                (rng.random::<f32>() - 0.5) * 0.3,
                                (rng.random::<f32>() - 0.5) * 0.1,
                            ]
                        })
                        .collect()
                })
                .collect(),
            part_poses: (0..11)
                .map(|i| {
                    let cell = [(i % 3) as f32, ((i / 3) % 2) as f32, (i / 6) as f32];
                    Pose::from_array(&[
                        1.2 * cell[0] + 0.2 * (rng.random::<f32>() - 0.5),
                        1.2 * cell[1] + 0.2 * (rng.random::<f32>() - 0.5),
                        1.2 * cell[2] + 0.2 * (rng.random::<f32>() - 0.5),
                        rng.random(),
                        rng.random(),
                        rng.random(),
                        rng.random(),
                    ])
                })
                .collect(),
            part_ids: classes.to_vec(),
            geo_part_ids: classes.to_vec(),
            contact_points: vec![0.0; 11 * 11 * 4],
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        })
        .collect()
}

/// The train step of [`bench_step`], one piece at a time (criterion drives it too).
pub struct StepBench {
    device: Device,
    data: Vec<PreparedShape>,
    ids: Vec<usize>,
    model: Option<Model>,
    optim: ModuleOptimizer,
    loss: LossConfig,
}

impl StepBench {
    /// A fresh paper-sized (or `model_cfg`-sized) model on `device` (autodiff is added here).
    pub fn new(
        model_cfg: &FitConfig,
        loss: &LossConfig,
        device: &Device,
        batch: usize,
        points: usize,
    ) -> StepBench {
        let ad = device.clone().autodiff();
        ad.seed(0);
        let batch = batch.max(1);
        let data = shapes(batch.max(2), points, 0);
        StepBench {
            model: Some(model_cfg.init(&ad)),
            device: ad,
            data,
            ids: (0..batch).collect(),
            optim: AdamWConfig::new().init(),
            loss: loss.clone(),
        }
    }

    /// One whole step with the data of step `i`; returns the time of forward + losses.
    pub fn step(&mut self, i: u64) -> Duration {
        let samples = training_samples(
            &self.data,
            &self.ids,
            1,
            fit_data::toolkit::NEGATIVES,
            &mut ChaCha8Rng::seed_from_u64(i),
        );
        let b = Batch::collate(&self.data, &samples);
        let model = self.model.take().expect("a model between steps");
        let t = Instant::now();
        let out = model.forward(&FitInput::from_batch(&b, &self.device));
        let matches = match_output(&b, &out, self.loss.match_points);
        let l = self.loss.forward(&out, &b, &matches);
        let forward = t.elapsed();
        let grads = GradientsParams::from_grads(l.total.backward(), &model);
        self.model = Some(self.optim.step(1e-4, model, grads));
        let _ = self.device.sync();
        forward
    }
}

/// What `--bench-eval` prints.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    /// The device, as Burn prints it.
    pub backend: String,
    /// Assemblies evaluated per repeat (k = 1, original toolkit).
    pub assemblies: usize,
    /// Samples per forward pass.
    pub batch: usize,
    /// Timed repeats.
    pub repeats: usize,
    /// Assemblies per second of the median repeat (predictions and metrics).
    pub assemblies_per_s: f64,
    /// Median wall time of the predictions (collating, forward, reading back), milliseconds.
    pub predict_ms_median: f64,
    /// Median wall time of the metrics (MA, SCD, SCD of the added parts, PA, CA), milliseconds.
    pub score_ms_median: f64,
    /// Peak resident memory of the process (Linux `VmHWM`), MB; `None` where unknown.
    pub peak_rss_mb: Option<f64>,
}

/// Times evaluation as `fit-eval` runs it (`eval::predict` then `eval::score_chunk`): every
/// k = 1 sample of `shapes` 11-part assemblies (each part missing in turn) with the original
/// toolkit, `batch` samples a forward, one warm-up and `repeats` timed repeats.
pub fn bench_eval(
    model_cfg: &FitConfig,
    device: &Device,
    shapes_count: usize,
    points: usize,
    batch: usize,
    repeats: usize,
) -> EvalReport {
    use crate::eval::{Predictor, predict, score_chunk};
    let model = model_cfg.init(device);
    let data = shapes(shapes_count.max(1), points, 7);
    let samples = eval_samples(&data, 1, ToolkitKind::Original, 0);
    let predictor = Predictor::Model(&model, device);
    let (mut total, mut pred_ms, mut score_ms) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=repeats {
        let t0 = Instant::now();
        let preds = predict(&predictor, &data, &samples, batch.max(1));
        let t1 = Instant::now();
        std::hint::black_box(score_chunk(&data, &samples, &preds, ToolkitKind::Original));
        if i > 0 {
            total.push(t0.elapsed().as_secs_f64());
            pred_ms.push((t1 - t0).as_secs_f64() * 1e3);
            score_ms.push(t1.elapsed().as_secs_f64() * 1e3);
        }
    }
    EvalReport {
        backend: format!("{device:?}"),
        assemblies: samples.len(),
        batch: batch.max(1),
        repeats,
        assemblies_per_s: samples.len() as f64 / median(total),
        predict_ms_median: median(pred_ms),
        score_ms_median: median(score_ms),
        peak_rss_mb: peak_rss_mb(),
    }
}

/// Runs one warm-up step and `steps` timed steps.
pub fn bench_step(
    model_cfg: &FitConfig,
    loss: &LossConfig,
    device: &Device,
    batch: usize,
    steps: usize,
    points: usize,
) -> StepReport {
    let mut bench = StepBench::new(model_cfg, loss, device, batch, points);
    let (mut step_ms, mut fwd_ms) = (Vec::new(), Vec::new());
    for i in 0..=steps {
        let t0 = Instant::now();
        let forward = bench.step(i as u64);
        if i > 0 {
            step_ms.push(t0.elapsed().as_secs_f64() * 1e3);
            fwd_ms.push(forward.as_secs_f64() * 1e3);
        }
    }
    StepReport {
        backend: format!("{device:?}"),
        batch: batch.max(1),
        steps,
        step_ms_median: median(step_ms),
        forward_ms_median: median(fwd_ms),
        peak_rss_mb: peak_rss_mb(),
    }
}
