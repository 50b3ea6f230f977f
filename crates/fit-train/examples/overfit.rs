//! The overfit diagnostic of `docs/training.md`: trains on the first `--shapes` training shapes
//! of a prepared folder and prints every loss term, so a newcomer can see which term a model
//! can (not) drive to zero.
//!
//! ```sh
//! cargo run --release -p fit-train --example overfit -- --config configs/quickstart.toml \
//!     --shapes 8 --steps 2000 [--fixed] [--set model.dropout=0]
//! ```
//!
//! - `--fixed`: one batch of samples (missing parts and toolkits drawn once), trained on at
//!   every step: can the network memorise them at all?
//! - default: fresh missing parts and toolkits from the same shapes at every step (the
//!   "8 shapes" case): can it learn the rule over a few shapes?
//!
//! Every `--log` steps it prints the step, each loss term and, on `--eval` fixed k = 1
//! original-toolkit samples of those shapes, MA / PA and the median |t − t*| of the samples
//! whose part was chosen right.

use std::path::PathBuf;

use anyhow::{Context, Result};
use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use clap::Parser;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use fit_data::batch::Batch;
use fit_data::partnet::Split;
use fit_data::prepared::Dataset;
use fit_data::toolkit::{ToolkitKind, training_samples};
use fit_model::FitInput;
use fit_model::matcher::match_output;
use fit_train::config::Config;
use fit_train::eval::{Predictor, limited_samples, predict, score_chunk};

#[derive(Parser)]
struct Args {
    #[arg(long)]
    config: PathBuf,
    #[arg(long = "set")]
    set: Vec<String>,
    #[arg(long, default_value_t = 8)]
    shapes: usize,
    #[arg(long, default_value_t = 2000)]
    steps: usize,
    #[arg(long, default_value_t = 100)]
    log: usize,
    #[arg(long)]
    fixed: bool,
    #[arg(long, default_value_t = 64)]
    eval: usize,
    #[arg(long, default_value = "cpu")]
    device: String,
}

fn main() -> Result<()> {
    let args = Args::parse();
    fit_train::allocator::tune_for_tensors();
    let text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    let (cfg, _) = Config::parse_with_overrides(&text, &args.config, &args.set)?;
    let t = &cfg.train;
    let mut shapes = Dataset::load(&cfg.data.prep, Split::Train)?.shapes;
    shapes.truncate(args.shapes);
    let device = fit_train::device::parse(&args.device)?;
    let ad = device.clone().autodiff();
    ad.seed(t.seed);
    let mut model = cfg.model.init(&ad);
    let mut optim = AdamWConfig::new()
        .with_weight_decay(t.weight_decay as f32)
        .init();
    let mut rng = ChaCha8Rng::seed_from_u64(t.seed);
    let all: Vec<usize> = (0..shapes.len()).collect();
    let draw = |rng: &mut ChaCha8Rng| {
        let mut idx = all.clone();
        idx.shuffle(rng);
        idx.truncate(t.batch_size.min(idx.len()));
        training_samples(&shapes, &idx, t.k_max, t.negatives, rng)
    };
    let fixed = draw(&mut rng);
    let eval_samples = limited_samples(&shapes, 1, ToolkitKind::Original, 7, args.eval);
    println!("step,total,c,t,r,s,sym,lr,ma,pa,t_err_median,t_err_unique,t_err_grouped");
    for step in 1..=args.steps {
        let samples = if args.fixed {
            fixed.clone()
        } else {
            draw(&mut rng)
        };
        let batch = Batch::collate_with(&shapes, &samples, cfg.model.class_scope);
        ad.seed(t.seed.wrapping_add(step as u64));
        let out = model.forward(&FitInput::from_batch(&batch, &ad));
        let matches = match_output(&batch, &out, cfg.loss.match_points);
        let loss = cfg.loss.forward(&out, &batch, &matches);
        let grads = GradientsParams::from_grads(loss.total.backward(), &model);
        let lr = t.learning_rate_at(step, args.steps);
        model = optim.step(lr, model, grads);
        if step % args.log == 0 || step == 1 {
            let l = loss.terms;
            let (ma, pa, terr, tu, tg) = evaluate(&model, &ad, &shapes, &eval_samples);
            println!(
                "{step},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{lr:.2e},{ma:.3},{pa:.3},{terr:.4},{tu:.4},{tg:.4}",
                l.total, l.classification, l.translation, l.rotation, l.shape, l.symmetry
            );
        }
    }
    Ok(())
}

/// MA, PA and the median translation error of the right choices on fixed samples.
fn evaluate(
    model: &fit_model::Model,
    device: &Device,
    shapes: &[fit_data::prepared::PreparedShape],
    samples: &[fit_data::toolkit::Sample],
) -> (f64, f64, f64, f64, f64) {
    let preds = predict(&Predictor::Model(model, device), shapes, samples, 32);
    let records = score_chunk(shapes, samples, &preds, ToolkitKind::Original);
    let n = records.len().max(1) as f64;
    let ma = records.iter().map(|r| r.metrics.ma).sum::<f64>() / n;
    let pa = records.iter().map(|r| r.metrics.pa).sum::<f64>() / n;
    let errs: Vec<(bool, f64)> = samples
        .iter()
        .zip(&preds)
        .filter_map(|(s, (scores, poses))| {
            let best = (0..scores.len()).max_by(|&a, &b| scores[a].total_cmp(&scores[b]))?;
            let c = &s.toolkit[best];
            if !c.correct {
                return None;
            }
            let shape = &shapes[s.shape];
            let truth = shape.part_poses[s.missing[0]].t;
            let p = poses[best].t;
            let class = shape.geo_part_ids[s.missing[0]];
            let siblings = shape.geo_part_ids.iter().filter(|&&c| c == class).count();
            let e =
                ((p[0] - truth[0]).powi(2) + (p[1] - truth[1]).powi(2) + (p[2] - truth[2]).powi(2))
                    .sqrt() as f64;
            Some((siblings > 1, e))
        })
        .collect();
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let mut all: Vec<f64> = errs.iter().map(|e| e.1).collect();
    let mut grouped: Vec<f64> = errs.iter().filter(|e| e.0).map(|e| e.1).collect();
    let mut unique: Vec<f64> = errs.iter().filter(|e| !e.0).map(|e| e.1).collect();
    (
        ma,
        pa,
        median(&mut all),
        median(&mut unique),
        median(&mut grouped),
    )
}
