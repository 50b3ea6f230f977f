//! Data benchmarks: FPS, surface sampling, one shape's preparation, and prepare throughput.
//! Run with `cargo bench -p fit-data`; criterion prints time per iteration and, for the
//! throughput group, shapes per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fit_data::partnet;
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::PrepareSettings;

fn fps(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let pts: Vec<fit_data::Point> = (0..10_000)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    c.bench_function("fps 1000 of 10000", |b| {
        b.iter(|| fit_data::sampling::farthest_point_sampling(std::hint::black_box(&pts), 1000))
    });
}

fn shape_preparation(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let pn = tmp.path().join("partnet");
    fit_data::synth::generate("chair", 20, 0, &pn).unwrap();
    let dir = pn.join(fit_data::synth::anno_id("chair", 0));
    let leaves = partnet::leaves(&partnet::read_hierarchy(&dir).unwrap());
    let meshes: Vec<_> = leaves
        .iter()
        .map(|l| fit_data::prepare::load_leaf(&dir, l).unwrap())
        .collect();
    let settings = PrepareSettings::defaults();
    c.bench_function(
        &format!("surface sampling 10000 points ({} parts)", meshes.len()),
        |b| {
            b.iter(|| {
                meshes
                    .iter()
                    .map(|m| {
                        fit_data::sampling::sample_surface(
                            m,
                            10_000,
                            &mut ChaCha8Rng::seed_from_u64(1),
                        )
                        .len()
                    })
                    .sum::<usize>()
            })
        },
    );
    c.bench_function(
        &format!("prepare one chair ({} parts)", meshes.len()),
        |b| b.iter(|| fit_data::prepare::prepare_meshes("b", &meshes, &settings)),
    );

    let mut group = c.benchmark_group("prepare throughput");
    group.sample_size(10);
    group.throughput(Throughput::Elements(20));
    group.bench_function("20 chairs, all cores", |b| {
        b.iter(|| {
            let out = tempfile::tempdir().unwrap();
            let opts = PrepareOptions {
                partnet: pn.clone(),
                category: "chair".into(),
                out: out.path().into(),
                split_dir: None,
                settings: settings.clone(),
                force: true,
                progress: false,
            };
            prepare(&opts).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, fps, shape_preparation);
criterion_main!(benches);
