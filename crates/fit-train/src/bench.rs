//! `fit-train --bench-step`: times the real FiT train step (sampling a training toolkit,
//! collating, matching, forward, all five losses, backward, AdamW) at the paper's sizes —
//! 10 given parts + 1 missing, a 30-part toolkit, 1000 points a part — and reports one JSON
//! line. The assemblies are random clouds (the cost does not depend on their content).

use std::time::{Duration, Instant};

use burn::optim::{AdamWConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use fit_data::batch::Batch;
use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::training_samples;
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
/// benchmarks' data).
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
                .map(|_| {
                    Pose::from_array(&[
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
                        rng.random::<f32>() - 0.5,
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
