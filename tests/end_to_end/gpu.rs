//! The GPU path (the `wgpu` feature; `scripts/test-gpu.sh`): the forward pass, the loss and one
//! AdamW step on wgpu against the CPU, the nearest-neighbour indices against the k-d tree, and
//! the step benchmark on wgpu.

use fit_data::partnet::Split;

use crate::train::bench_step;
use crate::util::{parameters, prepared, tiny_no_dropout};

/// CPU ↔ wgpu parity: the same weights (saved on the CPU, loaded on wgpu) and the same batch
/// through forward, loss and one AdamW step. Run by `.ci/run` with `--features wgpu`.
#[test]
fn gpu_parity_forward_loss_and_step_match_the_cpu() {
    use burn::module::Module;
    use burn::optim::{AdamWConfig, GradientsParams};
    use fit_data::batch::Batch;
    use fit_model::FitInput;
    use fit_model::matcher::match_output;

    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let (cfg, text) = tiny_no_dropout(&prep, &tmp.path().join("run"));
    let data = fit_data::prepared::Dataset::load(&prep, Split::Train).unwrap();
    let plan = fit_train::train::loader::TrainPlan {
        batch_size: 4,
        draw: fit_data::toolkit::TrainingDraw::paper(2, 6),
        seed: 3,
        classes: fit_data::batch::ClassScope::Joint,
        frame: fit_data::frame::Frame::Shape,
        augment: Default::default(),
    };
    let samples = fit_train::train::loader::batch_samples(&data.shapes, &plan, 1, 0, &[0, 1, 2, 3]);
    let batch = Batch::collate(&data.shapes, &samples);

    // A checkpoint written on the CPU ...
    let cpu = fit_train::device::parse("cpu").unwrap().autodiff();
    let validation = fit_train::train::trainee::Validation {
        batch: 8,
        ..Default::default()
    };
    let trainee =
        fit_train::train::checkpoint::trainee(&cfg.model, &cfg.loss, validation, &cpu, Some(7))
            .unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(fit_train::train::checkpoint::dir(&run)).unwrap();
    std::fs::write(run.join("config.toml"), &text).unwrap();
    trainee
        .clone()
        .into_record()
        .save(fit_train::train::checkpoint::file(&run, "model", 1))
        .unwrap();
    let resolved = fit_train::train::checkpoint::resolve(&run).unwrap();

    // ... loads on wgpu; both take one step on the same batch with the same matching.
    let gpu = fit_train::device::parse("wgpu").unwrap().autodiff();
    let matches = match_output(
        &batch,
        &trainee.fit.forward(&FitInput::from_batch(&batch, &cpu)),
        cfg.loss.match_points,
    );
    let step = |fit: fit_model::Model, device: &burn::prelude::Device| {
        let out = fit.forward(&FitInput::from_batch(&batch, device));
        let (logits, poses) = (host(out.logits.clone()), host(out.poses.clone()));
        let loss = cfg.loss.forward(&out, &batch, &matches);
        let grads = GradientsParams::from_grads(loss.total.backward(), &fit);
        let fit = AdamWConfig::new().init().step(1e-3, fit, grads);
        (logits, poses, loss.terms, parameters(&fit.valid()))
    };
    let (l_cpu, p_cpu, t_cpu, w_cpu) = step(
        fit_train::train::checkpoint::load(&resolved, &cpu).unwrap(),
        &cpu,
    );
    let (l_gpu, p_gpu, t_gpu, w_gpu) = step(
        fit_train::train::checkpoint::load(&resolved, &gpu).unwrap(),
        &gpu,
    );
    let close = |what: &str, a: &[f32], b: &[f32], tol: f32| {
        assert_eq!(a.len(), b.len(), "{what}");
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / (1.0 + x.abs()))
            .fold(0.0f32, f32::max);
        assert!(
            worst < tol,
            "{what}: worst relative difference {worst} ≥ {tol}"
        );
    };
    close("logits", &l_cpu, &l_gpu, 1e-3);
    close("poses", &p_cpu, &p_gpu, 1e-3);
    close("updated weights", &w_cpu, &w_gpu, 1e-3);
    let rel = (t_cpu.total - t_gpu.total).abs() / t_cpu.total.abs();
    assert!(rel < 1e-3, "loss: cpu {t_cpu:?} gpu {t_gpu:?}");
}

/// The GPU nearest-neighbour kernel (`fit_model::nearest`) against the CPU's k-d tree: the same
/// indices for random clouds (distinct distances, so no ties), over more than one cube of
/// threads and rows of different sizes; and `chamfer_nn` with padding masks gives the CPU's
/// value on wgpu.
#[test]
fn gpu_parity_nearest_indices_equal_the_kd_tree() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (b, n, m) = (3, 700, 450);
    let from: Vec<f32> = (0..b * n * 3).map(|_| rng.random::<f32>()).collect();
    let to: Vec<f32> = (0..b * m * 3).map(|_| rng.random::<f32>()).collect();
    let gpu = fit_train::device::parse("wgpu").unwrap();
    let t = |v: &[f32], rows: usize, device: &burn::prelude::Device| {
        burn::prelude::Tensor::<3>::from_data(
            burn::tensor::TensorData::new(v.to_vec(), [b, rows, 3]),
            device,
        )
    };
    let idx: Vec<i64> = fit_model::nearest::nearest_indices(t(&from, n, &gpu), t(&to, m, &gpu))
        .into_data()
        .convert::<i64>()
        .try_to_vec()
        .unwrap();
    assert_eq!(idx.len(), b * n);
    for bi in 0..b {
        let pts: Vec<fit_data::Point> = (0..m)
            .map(|j| {
                let o = (bi * m + j) * 3;
                [to[o], to[o + 1], to[o + 2]]
            })
            .collect();
        let tree = fit_data::nn::NearestIndex::new(&pts);
        for i in 0..n {
            let o = (bi * n + i) * 3;
            let (want, _) = tree.nearest(&[from[o], from[o + 1], from[o + 2]]).unwrap();
            assert_eq!(idx[bi * n + i], want as i64, "row {bi} point {i}");
        }
    }
    // Through chamfer_nn, with padding on both sides (and one row with no valid target).
    let mut fv = vec![true; b * n];
    let mut tv = vec![true; b * m];
    fv[n - 100..n].iter_mut().for_each(|v| *v = false);
    tv[m + 7..m + 300].iter_mut().for_each(|v| *v = false);
    tv[2 * m..].iter_mut().for_each(|v| *v = false);
    let cpu = fit_train::device::parse("cpu").unwrap();
    let on = |device: &burn::prelude::Device| {
        host(fit_model::chamfer::chamfer_nn(
            t(&from, n, device),
            &fv,
            t(&to, m, device),
            &tv,
        ))
    };
    let (c, g) = (on(&cpu), on(&gpu));
    assert_eq!(c.len(), b);
    assert_eq!(c[2], 0.0);
    for (x, y) in c.iter().zip(&g) {
        assert!(
            (x - y).abs() <= 1e-5 * (1.0 + x.abs()),
            "cpu {c:?} gpu {g:?}"
        );
    }
}

/// `fit-train --bench-step --device wgpu` runs through (a smoke run on CI's software Vulkan,
/// not a timing).
#[test]
fn gpu_parity_bench_step_runs_on_wgpu() {
    let v = bench_step(&["--device", "wgpu"]);
    assert!(v["step_ms_median"].as_f64().unwrap() > 0.0, "{v}");
}

fn host<const D: usize>(t: burn::prelude::Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec().unwrap()
}
