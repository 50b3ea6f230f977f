//! The training engine behind `fit-train`: AdamW at a constant learning rate over shuffled
//! batches of assemblies, each with k ~ U{1..k_max} missing parts and a training toolkit
//! (10 − k own parts + 20 from the other assemblies of the batch); bipartite matching; the
//! weighted loss; validation (k = 1, original toolkit) after every epoch; a CSV of the loss
//! terms and validation metrics, drawn as `curves.png`; checkpoints every epoch (`last`) and of the best validation
//! MA (then PA) (`best`).
//!
//! Determinism: initialisation is seeded by `seed`; each epoch's shuffle, each batch's
//! samples and the dropout generator are seeded by `(seed, epoch[, batch])`, so a run resumed
//! from its last checkpoint continues exactly as the uninterrupted run would.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use burn::module::Module;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use fit_data::batch::Batch;
use fit_data::partnet::Split;
use fit_data::prepare::stable_hash;
use fit_data::prepared::Dataset;
use fit_data::toolkit::{ToolkitKind, training_samples};
use fit_model::loss::LossTerms;
use fit_model::matcher::match_output;
use fit_model::{Fit, FitInput};

use crate::checkpoint::{self, State};
use crate::config::Config;
use crate::eval::{EvalRun, Predictor, evaluate};
use crate::metrics::{Summary, summarise};

/// Options of a run besides the config.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Continue from `OUT/checkpoints/last`.
    pub resume: bool,
    /// Show progress bars.
    pub progress: bool,
    /// Stop after this many epochs of this invocation (for tests of resuming); 0 = no limit.
    pub stop_after: usize,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Epoch rows (as in `metrics.csv`).
    pub epochs: Vec<EpochRow>,
    /// Where the run's files are.
    pub out: PathBuf,
}

/// One row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct EpochRow {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean loss terms over the epoch's batches.
    pub loss: LossTerms,
    /// Validation metrics (k = 1, original toolkit).
    pub val: Summary,
    /// Wall-clock seconds of the epoch (training + validation).
    pub seconds: f64,
}

const CSV_HEADER: &str = "epoch,loss,l_c,l_t,l_r,l_s,l_sym,val_ma,val_scd,val_pa,val_ca,val_samples,seconds";

impl EpochRow {
    fn csv(&self) -> String {
        let (l, v) = (&self.loss, &self.val);
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.2}",
            self.epoch, l.total, l.classification, l.translation, l.rotation, l.shape, l.symmetry, v.ma, v.scd, v.pa, v.ca, v.samples, self.seconds
        )
    }
}

/// `OUT/checkpoints/last`.
pub fn last_dir(out: &Path) -> PathBuf {
    out.join("checkpoints").join("last")
}

/// `OUT/checkpoints/best`.
pub fn best_dir(out: &Path) -> PathBuf {
    out.join("checkpoints").join("best")
}

fn mean_terms(terms: &[LossTerms]) -> LossTerms {
    let n = terms.len().max(1) as f64;
    let sum = |f: fn(&LossTerms) -> f64| terms.iter().map(f).sum::<f64>() / n;
    LossTerms {
        total: sum(|t| t.total),
        classification: sum(|t| t.classification),
        translation: sum(|t| t.translation),
        rotation: sum(|t| t.rotation),
        shape: sum(|t| t.shape),
        symmetry: sum(|t| t.symmetry),
    }
}

fn bar(len: u64, show: bool, prefix: String) -> indicatif::ProgressBar {
    let b = fit_data::cli::progress_bar(len, show, "{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})");
    b.set_prefix(prefix);
    b
}

/// Validation: k = 1, original toolkit, at most `limit` samples.
pub fn validate(model: &Fit, device: &Device, data: &Dataset, cfg: &Config, limit: usize, show: bool) -> Summary {
    let b = bar(0, show, "validate".into());
    let records = evaluate(&Predictor::Model(model, device), &data.shapes, 1, ToolkitKind::Original, EvalRun { seed: cfg.eval.seed, batch_size: cfg.eval.batch_size, limit }, &b);
    b.finish_and_clear();
    summarise(records.iter().map(|r| &r.metrics))
}

/// Trains as the config says, writing into `cfg.train.out`.
pub fn train(cfg: &Config, config_text: &str, device: &Device, opts: &RunOptions) -> Result<RunReport> {
    let t = &cfg.train;
    let out = t.out.clone();
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut train_data = Dataset::load(&cfg.data.prep, Split::Train).context("loading the training split")?;
    let val_data = Dataset::load(&cfg.data.prep, Split::Val).context("loading the validation split")?;
    if t.max_train_shapes > 0 {
        train_data.shapes.truncate(t.max_train_shapes);
    }
    if train_data.shapes.is_empty() {
        bail!("{}: the training split has no shapes", cfg.data.prep.display());
    }
    let shapes = &train_data.shapes;
    let ad = device.clone().autodiff();
    let new_optim = || AdamWConfig::new().with_weight_decay(t.weight_decay as f32).init();

    let csv_path = out.join("metrics.csv");
    let (mut model, mut optim, mut state, mut rows) = if opts.resume && checkpoint::exists(&last_dir(&out)) {
        let (m, s) = checkpoint::load_model(&last_dir(&out), &ad)?;
        if s.model != cfg.model {
            bail!("{}: the checkpoint's model differs from the config's [model]; resume with the config it was trained with", last_dir(&out).display());
        }
        let o = checkpoint::load_optimizer(&last_dir(&out), new_optim())?;
        let rows = read_rows(&csv_path, s.epoch);
        (m, o, s, rows)
    } else {
        ad.seed(t.seed);
        let m = cfg.model.init(&ad);
        (m, new_optim(), State { epoch: 0, best: None, model: cfg.model.clone(), score_threshold: None }, Vec::new())
    };
    fit_data::io::write_atomic(&out.join("config.toml"), |w| w.write_all(config_text.as_bytes()))?;
    write_rows(&csv_path, &rows)?;

    let steps = shapes.len().div_ceil(t.batch_size);
    let mut done_now = 0;
    while state.epoch < t.epochs {
        if opts.stop_after > 0 && done_now == opts.stop_after {
            break;
        }
        let epoch = state.epoch + 1;
        let started = Instant::now();
        ad.seed(stable_hash(&[b"dropout", &t.seed.to_le_bytes(), &(epoch as u64).to_le_bytes()]));
        let mut order: Vec<usize> = (0..shapes.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(stable_hash(&[b"shuffle", &t.seed.to_le_bytes(), &(epoch as u64).to_le_bytes()])));
        let progress = bar(steps as u64, opts.progress, format!("epoch {epoch}/{}", t.epochs));
        let mut terms = Vec::with_capacity(steps);
        for (step, chunk) in order.chunks(t.batch_size).enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(stable_hash(&[b"batch", &t.seed.to_le_bytes(), &(epoch as u64).to_le_bytes(), &(step as u64).to_le_bytes()]));
            let samples = training_samples(shapes, chunk, t.k_max, t.negatives, &mut rng);
            let batch = Batch::collate(shapes, &samples);
            let output = model.forward(&FitInput::from_batch(&batch, &ad));
            let matches = match_output(&batch, &output, cfg.loss.match_points);
            let loss = cfg.loss.forward(&output, &batch, &matches);
            if !loss.terms.total.is_finite() {
                progress.abandon();
                let kept = if state.epoch > 0 { format!("the last good checkpoint (epoch {}) is kept in {}", state.epoch, last_dir(&out).display()) } else { "no checkpoint was written yet".into() };
                bail!("non-finite loss at epoch {epoch}, batch {} ({:?}); training stopped, {kept}", step + 1, loss.terms);
            }
            let grads = GradientsParams::from_grads(loss.total.backward(), &model);
            model = optim.step(t.learning_rate, model, grads);
            progress.set_message(format!("loss {:.4}", loss.terms.total));
            progress.inc(1);
            terms.push(loss.terms);
        }
        progress.finish_and_clear();
        let val = validate(&model.valid(), device, &val_data, cfg, t.val_samples, opts.progress);
        let row = EpochRow { epoch, loss: mean_terms(&terms), val, seconds: started.elapsed().as_secs_f64() };
        if opts.progress {
            eprintln!(
                "epoch {epoch:>4}: loss {:.4} (c {:.4} t {:.5} r {:.5} s {:.5} sym {:.5})  val MA {:.3} PA {:.3}  {:.0}s",
                row.loss.total, row.loss.classification, row.loss.translation, row.loss.rotation, row.loss.shape, row.loss.symmetry, val.ma, val.pa, row.seconds
            );
        }
        state.epoch = epoch;
        let better = state.best.is_none_or(|(ma, pa, _)| (val.ma, val.pa) > (ma, pa));
        if better {
            state.best = Some((val.ma, val.pa, epoch));
        }
        checkpoint::save(&last_dir(&out), &model, Some(&optim), &state)?;
        if better {
            checkpoint::save(&best_dir(&out), &model, None, &state)?;
        }
        rows.push(row);
        write_rows(&csv_path, &rows)?;
        crate::plot::write_png(&rows, &out.join("curves.png"))?;
        done_now += 1;
    }
    Ok(RunReport { epochs: rows, out })
}

fn write_rows(path: &Path, rows: &[EpochRow]) -> Result<()> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        text.push_str(&r.csv());
        text.push('\n');
    }
    fit_data::io::write_atomic(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

/// The rows of a `metrics.csv` up to `epoch` (a resumed run continues the file).
pub fn read_rows(path: &Path, epoch: usize) -> Vec<EpochRow> {
    let Ok(text) = std::fs::read_to_string(path) else { return Vec::new() };
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<f64> = line.split(',').map(|x| x.parse::<f64>().unwrap_or(f64::NAN)).collect();
            if f.len() != 13 || f[0] as usize > epoch {
                return None;
            }
            Some(EpochRow {
                epoch: f[0] as usize,
                loss: LossTerms { total: f[1], classification: f[2], translation: f[3], rotation: f[4], shape: f[5], symmetry: f[6] },
                val: Summary { ma: f[7], scd: f[8], pa: f[9], ca: f[10], samples: f[11] as usize },
                seconds: f[12],
            })
        })
        .collect()
}

/// Checks that a model trained to the same point is identical (used by the resume test).
pub fn parameters(model: &Fit) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl burn::module::ModuleVisitor for Collect {
        fn visit_float<const D: usize>(&mut self, param: &burn::module::Param<Tensor<D>>) {
            self.0.extend(param.val().into_data().convert::<f32>().try_to_vec::<f32>().unwrap_or_default());
        }
    }
    let mut c = Collect(Vec::new());
    model.visit(&mut c);
    c.0
}

