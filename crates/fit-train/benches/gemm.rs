//! The machine's floating-point limit and `gemm`'s rate at this model's matrix shapes: when
//! a step is slower than a target, whether the matrix kernels are the limit, measured alone.
//!
//! Two groups, each reporting FLOP/s as criterion's element throughput (`Gelem/s` = GFLOP/s):
//!
//! - `peak`: one thread's fused multiply-adds on 256-bit registers with twelve independent
//!   accumulators, nothing loaded or stored in the loop — the most single-precision arithmetic a
//!   core of this machine retires, and the same on 512-bit registers where the CPU has AVX-512
//!   (`gemm`'s kernels there). Every other figure is read against it.
//! - `gemm`: `fit_model::pointnet::matmul`, the host PointNet pass's `gemm::gemm` call (flex's
//!   matrix product makes the same: row-major, `f32`, β = 0), on one thread
//!   (`Parallelism::None`, what the host pass and flex's small products use) and on rayon's
//!   pool (`Rayon(0)`, what flex uses above 2 M multiply-adds), at the shapes the paper-sized
//!   evaluation and step run: PointNet's three layers over a tile of 128 points (the host pass)
//!   and over 16 000 points (the tensor path of training), the transformer's projections and
//!   feed-forward at width 288 over an evaluation batch (32 assemblies × 10 tokens) and a train
//!   batch (8 × 30 candidates).
//!
//! `cargo bench --profile release -p fit-train --bench gemm` (the `bench` profile adds debug
//! information and so rebuilds every crate); docs/performance.md reads the numbers.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fit_model::pointnet::matmul;

/// Multiply-adds per accumulator in one `peak` iteration.
const FMA_STEPS: usize = 1 << 16;
/// Independent accumulators: more than an FMA's latency × its issue width, so the loop is bound
/// by throughput, not by one dependency chain.
const ACCUMULATORS: usize = 12;

/// `FMA_STEPS` rounds of `acc[i] = acc[i] · m + a` over twelve 8-lane registers, on AVX2 + FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fma_loop(seed: f32) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm256_set1_ps(seed); ACCUMULATORS];
    let m = _mm256_set1_ps(0.999_999);
    let a = _mm256_set1_ps(1e-7);
    for _ in 0..FMA_STEPS {
        for r in acc.iter_mut() {
            *r = _mm256_fmadd_ps(*r, m, a);
        }
    }
    let mut sum = _mm256_setzero_ps();
    for r in acc {
        sum = _mm256_add_ps(sum, r);
    }
    let mut lanes = [0f32; 8];
    // SAFETY: `lanes` holds exactly the 8 floats an unaligned 256-bit store writes.
    unsafe { _mm256_storeu_ps(lanes.as_mut_ptr(), sum) };
    lanes.iter().sum()
}

/// The same loop on 512-bit registers (16 lanes), where the CPU has AVX-512 — `gemm`'s
/// `x86-v4` kernels use them there, so this is the peak its figures are read against.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma_loop_512(seed: f32) -> f32 {
    use std::arch::x86_64::*;
    let mut acc = [_mm512_set1_ps(seed); ACCUMULATORS];
    let m = _mm512_set1_ps(0.999_999);
    let a = _mm512_set1_ps(1e-7);
    for _ in 0..FMA_STEPS {
        for r in acc.iter_mut() {
            *r = _mm512_fmadd_ps(*r, m, a);
        }
    }
    let mut sum = _mm512_setzero_ps();
    for r in acc {
        sum = _mm512_add_ps(sum, r);
    }
    _mm512_reduce_add_ps(sum)
}

fn peak(c: &mut Criterion) {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
        let mut group = c.benchmark_group("peak");
        // 8 lanes × 2 FLOP a multiply-add.
        group.throughput(Throughput::Elements(
            (FMA_STEPS * ACCUMULATORS * 8 * 2) as u64,
        ));
        group.bench_function("fma 256-bit, one thread", |bn| {
            // SAFETY: AVX2 and FMA were detected above.
            bn.iter(|| unsafe { fma_loop(black_box(1.0)) })
        });
        if is_x86_feature_detected!("avx512f") {
            // 16 lanes × 2 FLOP a multiply-add.
            group.throughput(Throughput::Elements(
                (FMA_STEPS * ACCUMULATORS * 16 * 2) as u64,
            ));
            group.bench_function("fma 512-bit, one thread", |bn| {
                // SAFETY: AVX-512F was detected just above.
                bn.iter(|| unsafe { fma_loop_512(black_box(1.0)) })
            });
        }
        group.finish();
        return;
    }
    let _ = c;
    eprintln!("peak: skipped (needs x86-64 with AVX2 and FMA)");
}

/// The shapes `(name, m, k, n)` of the paper-sized evaluation and train step.
const SHAPES: [(&str, usize, usize, usize); 9] = [
    ("pointnet tile 128 x 3 -> 64", 128, 3, 64),
    ("pointnet tile 128 x 64 -> 128", 128, 64, 128),
    ("pointnet tile 128 x 128 -> 256", 128, 128, 256),
    ("pointnet 16000 x 64 -> 128", 16_000, 64, 128),
    ("pointnet 16000 x 128 -> 256", 16_000, 128, 256),
    ("eval tokens 320 x 288 -> 288", 320, 288, 288),
    ("eval tokens 320 x 288 -> 1024", 320, 288, 1024),
    ("eval tokens 320 x 1024 -> 288", 320, 1024, 288),
    ("train tokens 240 x 288 -> 1024", 240, 288, 1024),
];

fn products(c: &mut Criterion) {
    // Values in [-1, 1) from a fixed sequence: the rate does not depend on them, but denormals
    // or NaNs would.
    let fill = |len: usize, salt: usize| -> Vec<f32> {
        (0..len)
            .map(|i| ((i * 7919 + salt) % 2003) as f32 / 1001.5 - 1.0)
            .collect()
    };
    for (label, parallelism) in [
        ("gemm one thread", gemm::Parallelism::None),
        ("gemm rayon", gemm::Parallelism::Rayon(0)),
    ] {
        let mut group = c.benchmark_group(label);
        for (name, m, k, n) in SHAPES {
            let (a, b) = (fill(m * k, 1), fill(k * n, 2));
            let mut out = vec![0f32; m * n];
            group.throughput(Throughput::Elements((2 * m * k * n) as u64));
            group.bench_function(name, |bn| {
                bn.iter(|| {
                    matmul(
                        &mut out,
                        black_box(&a),
                        black_box(&b),
                        (m, k, n),
                        parallelism,
                    );
                    black_box(out[0])
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, peak, products);
criterion_main!(benches);
