//! Model benchmarks at the paper's sizes: part-level and shape-level Chamfer
//! (forward, and forward + backward; and the host-side part Chamfer of the metrics), PointNet
//! forward, the whole train step, and evaluation throughput (assemblies/s, k = 1, original
//! toolkit, scores and metrics included); and, in isolation, what a new tensor costs on the
//! backend (`allocation`: Burn 0.22's flex zero-fills a `Vec<u8>` and then copies it into a
//! 16-byte-aligned block for every `empty` / `zeros`, matmul outputs and backward buffers
//! included; `docs/performance.md`).
//!
//! `cargo bench -p fit-train --bench model` (flex); add `--features ndarray` and set
//! `FIT_BENCH_DEVICE=ndarray` for the other CPU backend.

use burn::prelude::*;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fit_data::toolkit::{ToolkitKind, eval_samples};
use fit_model::chamfer::{chamfer_dense, chamfer_nn};
use fit_model::pointnet::PointNetConfig;
use fit_model::{FitConfig, LossConfig};
use fit_train::bench::{StepBench, shapes};
use fit_train::eval::{Predictor, predict, score_chunk};

fn device() -> Device {
    fit_train::allocator::tune_for_tensors();
    let name = std::env::var("FIT_BENCH_DEVICE").unwrap_or_else(|_| "cpu".into());
    fit_train::device::parse(&name).unwrap_or_else(|e| panic!("FIT_BENCH_DEVICE: {e}"))
}

fn clouds(b: usize, n: usize, seed: u64, device: &Device) -> Tensor<3> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let v: Vec<f32> = (0..b * n * 3).map(|_| rng.random::<f32>()).collect();
    Tensor::from_data(burn::tensor::TensorData::new(v, [b, n, 3]), device)
}

fn chamfer(c: &mut Criterion) {
    let dev = device();
    let ad = dev.clone().autodiff();
    let mut group = c.benchmark_group("chamfer");
    group.sample_size(10);
    // Part level (L_r): the matched candidate under two rotations, 8 pairs of 1000 points.
    let (a, b) = (clouds(8, 1000, 1, &dev), clouds(8, 1000, 2, &dev));
    group.bench_function("part dense 8x1000 forward", |bn| {
        bn.iter(|| chamfer_dense(a.clone(), b.clone()).into_data())
    });
    let (aa, ba) = (clouds(8, 1000, 1, &ad), clouds(8, 1000, 2, &ad));
    group.bench_function("part dense 8x1000 forward+backward", |bn| {
        bn.iter(|| {
            let x = aa.clone().require_grad();
            chamfer_dense(x.clone(), ba.clone()).sum().backward();
        })
    });
    // Shape level (L_s, L_sym): whole assemblies, 11 000 points (the paper's 11 parts) and 20 000.
    for n in [11_000usize, 20_000] {
        let valid = vec![true; 8 * n];
        let (x, y) = (clouds(8, n, 3, &dev), clouds(8, n, 4, &dev));
        group.bench_function(format!("shape nn 8x{n} forward"), |bn| {
            bn.iter(|| chamfer_nn(x.clone(), &valid, y.clone(), &valid).into_data())
        });
        let (xa, ya) = (clouds(8, n, 3, &ad), clouds(8, n, 4, &ad));
        group.bench_function(format!("shape nn 8x{n} forward+backward"), |bn| {
            bn.iter(|| {
                let x = xa.clone().require_grad();
                chamfer_nn(x.clone(), &valid, ya.clone(), &valid)
                    .sum()
                    .backward();
            })
        });
    }
    // Host side (the metrics and the matcher): one pair of part clouds, two k-d trees against
    // the dense pass of `nearest_both`, at the quickstart's and the paper's points a part.
    for n in [256usize, 1000] {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut part = |dx: f32| -> Vec<fit_data::Point> {
            (0..n)
                .map(|_| [rng.random::<f32>() + dx, rng.random(), rng.random()])
                .collect()
        };
        let (p, q) = (part(0.0), part(0.3));
        group.bench_function(format!("host part pair {n} k-d trees"), |bn| {
            bn.iter(|| fit_data::chamfer::chamfer(&p, &q))
        });
        group.bench_function(format!("host part pair {n} dense pass"), |bn| {
            bn.iter(|| fit_data::chamfer::chamfer_small(&p, &q))
        });
    }
    group.finish();
}

fn pointnet(c: &mut Criterion) {
    let dev = device();
    let net = PointNetConfig {
        widths: vec![64, 128, 256],
        backward: Default::default(),
    }
    .init(&dev);
    // One train batch's clouds before deduplication: 8 × (10 given + 30 candidates).
    let x = clouds(320, 1000, 5, &dev).reshape([1, 320, 1000, 3]);
    let mut group = c.benchmark_group("pointnet");
    group.sample_size(10);
    group.bench_function("forward 320 clouds x 1000 points", |bn| {
        bn.iter(|| net.forward(x.clone()).into_data())
    });
    group.finish();
}

fn train_step(c: &mut Criterion) {
    let mut bench = StepBench::new(
        &FitConfig::default(),
        &LossConfig::default(),
        &device(),
        8,
        1000,
    );
    bench.step(0);
    let mut i = 1;
    let mut group = c.benchmark_group("train step");
    group.sample_size(10);
    group.bench_function("paper sizes, batch 8", |bn| {
        bn.iter(|| {
            i += 1;
            bench.step(i)
        })
    });
    group.finish();
}

fn eval_throughput(c: &mut Criterion) {
    let dev = device();
    let model = FitConfig::default().init(&dev);
    let data = shapes(16, 1000, 7);
    let samples = eval_samples(&data, 1, ToolkitKind::Original, 0);
    let predictor = Predictor::Model(&model, &dev);
    let mut group = c.benchmark_group("evaluation");
    group.sample_size(10);
    group.throughput(Throughput::Elements(samples.len() as u64));
    group.bench_function(
        format!("k=1 original, {} assemblies, batch 32", samples.len()),
        |bn| {
            bn.iter_batched(
                || samples.clone(),
                |s| {
                    let preds = predict(&predictor, &data, &s, 32);
                    score_chunk(&data, &s, &preds, ToolkitKind::Original)
                },
                BatchSize::LargeInput,
            )
        },
    );
    group.finish();
}

/// A new 16 MB tensor on the backend against what the allocation itself needs: a zeroed host
/// buffer (`vec![0f32; n]`) and a zeroed buffer plus one copy of it (what flex's `empty` does).
fn allocation(c: &mut Criterion) {
    let dev = device();
    let n = 4 << 20; // 4 Mi f32 = 16 MB, a PointNet layer's output at the paper's sizes
    let mut group = c.benchmark_group("allocation");
    group.throughput(Throughput::Bytes(4 * n as u64));
    group.bench_function("Tensor::empty 16 MB", |bn| {
        bn.iter(|| Tensor::<2>::empty([n / 1024, 1024], &dev))
    });
    group.bench_function("Tensor::zeros 16 MB", |bn| {
        bn.iter(|| Tensor::<2>::zeros([n / 1024, 1024], &dev))
    });
    group.bench_function("host: zeroed Vec 16 MB", |bn| {
        bn.iter(|| std::hint::black_box(vec![0f32; n]))
    });
    group.bench_function("host: zeroed Vec + one copy 16 MB", |bn| {
        bn.iter(|| {
            let zeroed = vec![0u8; 4 * n];
            std::hint::black_box(zeroed.clone())
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    chamfer,
    pointnet,
    train_step,
    eval_throughput,
    allocation
);
criterion_main!(benches);
