//! Model-level properties: padding, determinism, gradients to every parameter, the losses on
//! known cases, and overfitting one batch.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::{AdamWConfig, GradientsParams};
use burn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fit_data::batch::Batch;
use fit_data::geometry::Pose;
use fit_data::toolkit::{Candidate, Sample};
use fit_model::fit::PoseConcat;
use fit_model::{FitConfig, FitInput, FitOutput, LossConfig, ModelKind};

mod common;
use common::{N, host, samples, shape, shapes, small_config};

/// Every model kind: FiT and the baselines.
const KINDS: [ModelKind; 4] = [
    ModelKind::Fit,
    ModelKind::GlobalFeature,
    ModelKind::Complement,
    ModelKind::Dgl,
];

#[test]
fn padded_slots_never_change_real_outputs() {
    for kind in KINDS {
        padded_slots_never_change_real_outputs_of(kind);
    }
}

fn padded_slots_never_change_real_outputs_of(kind: ModelKind) {
    let device = Device::default();
    device.seed(0);
    let model = FitConfig {
        kind,
        ..small_config()
    }
    .init(&device);
    let shapes = shapes();
    let all = samples(&shapes, 3);
    // Sample 2 (3 parts) alone, and in a batch with larger samples, then with garbage padding.
    let alone = Batch::collate(&shapes, &all[2..3]);
    let mut mixed = Batch::collate(&shapes, &[all[0].clone(), all[1].clone(), all[2].clone()]);
    assert!(mixed.max_given > alone.max_given || mixed.max_candidates > alone.max_candidates);
    let out_alone = model.forward(&FitInput::from_batch(&alone, &device));
    let run = |b: &Batch| model.forward(&FitInput::from_batch(b, &device));
    let out_mixed = run(&mixed);
    // Identical clouds (same-class parts, the padding) are held once: PointNet runs on fewer
    // clouds than there are slots, and the outputs below still match sample 2 alone.
    let slots = mixed.size * (mixed.max_given + mixed.max_candidates);
    assert!(FitInput::from_batch(&mixed, &device).clouds.dims()[0] < slots);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for (i, m) in mixed.given_mask.iter().enumerate() {
        if *m == 0.0 {
            let o = i * N * 3;
            mixed.given_points[o..o + N * 3]
                .iter_mut()
                .for_each(|x| *x = rng.random::<f32>() * 10.0);
        }
    }
    for (i, m) in mixed.cand_mask.iter().enumerate() {
        if *m == 0.0 {
            let o = i * N * 3;
            mixed.cand_points[o..o + N * 3]
                .iter_mut()
                .for_each(|x| *x = rng.random::<f32>() * 10.0);
        }
    }
    let out_garbage = run(&mixed);
    let c_alone = alone.max_candidates;
    let c_mixed = mixed.max_candidates;
    let real = all[2].toolkit.len();
    let (la, lm, lg) = (
        host(out_alone.logits),
        host(out_mixed.logits),
        host(out_garbage.logits),
    );
    let (pa, pm, pg) = (
        host(out_alone.poses),
        host(out_mixed.poses),
        host(out_garbage.poses),
    );
    for j in 0..real {
        let (a, m, gb) = (la[j], lm[2 * c_mixed + j], lg[2 * c_mixed + j]);
        assert!(
            (a - m).abs() < 1e-4 && (a - gb).abs() < 1e-4,
            "{kind:?} logit {j}: {a} {m} {gb}"
        );
        for d in 0..7 {
            let a = pa[j * 7 + d];
            assert!(
                (a - pm[(2 * c_mixed + j) * 7 + d]).abs() < 1e-4
                    && (a - pg[(2 * c_mixed + j) * 7 + d]).abs() < 1e-4,
                "{kind:?} pose {j}"
            );
        }
    }
    assert_eq!(c_alone, real);
}

#[test]
fn seeded_forward_is_deterministic() {
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 1));
    let run = || {
        let device = Device::default();
        device.seed(42);
        let model = small_config().init(&device);
        host(model.forward(&FitInput::from_batch(&batch, &device)).poses)
    };
    assert_eq!(run(), run());
}

/// Dropout (0.1 in the config) acts in a training forward only, with masks that follow the
/// calling thread's dropout seed: on the autodiff device the same seed gives the same poses and
/// another seed other poses; without autodiff (validation, evaluation) the seed changes nothing.
#[test]
fn training_forward_follows_the_dropout_seed_and_inference_ignores_it() {
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 1));
    let poses = |device: &Device, dropout_seed: u64| {
        device.seed(42);
        let model = small_config().init(device);
        fit_model::seed_dropout(dropout_seed);
        host(model.forward(&FitInput::from_batch(&batch, device)).poses)
    };
    let training = Device::default().autodiff();
    assert_eq!(poses(&training, 1), poses(&training, 1));
    assert_ne!(poses(&training, 1), poses(&training, 2));
    let inference = Device::default();
    assert_eq!(poses(&inference, 1), poses(&inference, 2));
}

/// Every float parameter, flattened.
struct Collect(Vec<Vec<f32>>);
impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.push(host(param.val()));
    }
}

fn params<M: Module>(m: &M) -> Vec<Vec<f32>> {
    let mut c = Collect(Vec::new());
    m.visit(&mut c);
    c.0
}

#[test]
fn one_optimiser_step_changes_every_parameter() {
    let device = Device::default().autodiff();
    device.seed(1);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 2));
    let variants = [
        (ModelKind::Fit, PoseConcat::Both),
        (ModelKind::Fit, PoseConcat::None),
        (ModelKind::GlobalFeature, PoseConcat::Both),
        (ModelKind::Complement, PoseConcat::Both),
        (ModelKind::Dgl, PoseConcat::Both),
    ];
    for (kind, pose_concat) in variants {
        let model = FitConfig {
            kind,
            pose_concat,
            ..small_config()
        }
        .init(&device);
        let before = params(&model);
        let loss = LossConfig::default();
        let out = model.forward(&FitInput::from_batch(&batch, &device));
        let matches = fit_model::matcher::match_output(&batch, &out, 16);
        let l = loss.forward(&out, &batch, &matches);
        assert!(
            l.terms.total.is_finite() && l.terms.classification > 0.0 && l.terms.shape > 0.0,
            "{:?}",
            l.terms
        );
        let grads = GradientsParams::from_grads(l.total.backward(), &model);
        let mut optim = AdamWConfig::new().init();
        let model = optim.step(1e-3, model, grads);
        let after = params(&model);
        assert_eq!(before.len(), after.len());
        for (i, (a, b)) in before.iter().zip(&after).enumerate() {
            assert!(
                a.iter().zip(b).any(|(x, y)| x != y),
                "parameter {i} (of {}) of {kind:?} did not change with {pose_concat:?}",
                before.len()
            );
        }
    }
}

/// Identity poses for every candidate slot.
fn identity_poses(batch: &Batch) -> Vec<f32> {
    [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0].repeat(batch.size * batch.max_candidates)
}

/// A prediction that puts every matched candidate at its ground-truth pose.
fn perfect_output(batch: &Batch, matches: &[Vec<usize>], device: &Device) -> FitOutput {
    let (b, c, k) = (batch.size, batch.max_candidates, batch.max_missing);
    let mut poses = vec![0.0f32; b * c * 7];
    let mut logits = vec![-20.0f32; b * c];
    for (bi, m) in matches.iter().enumerate() {
        for (i, &cand) in m.iter().enumerate() {
            poses[(bi * c + cand) * 7..(bi * c + cand) * 7 + 7]
                .copy_from_slice(&batch.missing_poses[(bi * k + i) * 7..(bi * k + i) * 7 + 7]);
            logits[bi * c + cand] = 20.0;
        }
    }
    for j in 0..b * c {
        if poses[j * 7 + 3..j * 7 + 7].iter().all(|&x| x == 0.0) {
            poses[j * 7 + 3] = 1.0;
        }
    }
    let logits = Tensor::<2>::from_data(burn::tensor::TensorData::new(logits, [b, c]), device);
    let poses = Tensor::<3>::from_data(burn::tensor::TensorData::new(poses, [b, c, 7]), device);
    FitOutput {
        logits,
        poses,
        memory: Tensor::zeros([b, 1, 1], device),
    }
}

#[test]
fn perfect_prediction_has_zero_pose_losses() {
    let device = Device::default();
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 4));
    let matches = fit_model::matcher::match_batch(&batch, &identity_poses(&batch), N);
    let out = perfect_output(&batch, &matches, &device);
    let l = LossConfig {
        symmetry: 0.0,
        ..LossConfig::default()
    }
    .forward(&out, &batch, &matches);
    assert!(
        l.terms.translation < 1e-10 && l.terms.rotation < 1e-8 && l.terms.shape < 1e-8,
        "{:?}",
        l.terms
    );
    assert!(l.terms.classification < 1e-6, "{:?}", l.terms);
    // The matcher picks, for each missing part, a distinct candidate of zero cost: the part's
    // own copy or an identical part of the same shape (these test shapes share clouds exactly).
    for (s, m) in samples(&shapes, 4).iter().zip(&matches) {
        assert_eq!(m.len(), s.missing.len());
        for (i, &cand) in m.iter().enumerate() {
            let c = s.toolkit[cand];
            assert_eq!(c.shape, s.shape);
            assert_eq!(
                shapes[c.shape].geo_part_ids[c.part],
                shapes[s.shape].geo_part_ids[s.missing[i]]
            );
        }
    }
}

#[test]
fn symmetric_assembly_has_zero_symmetry_loss() {
    let device = Device::default();
    // Parts 0/1 and 2/3 mirror each other across x = 0; part 4 sits on the plane symmetrically.
    let mut s = shape(7, &[0, 0, 1, 1, 2]);
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let sym_cloud: Vec<[f32; 3]> = (0..N / 2)
        .flat_map(|_| {
            let p = [
                rng.random::<f32>() * 0.1,
                rng.random::<f32>(),
                rng.random::<f32>(),
            ];
            [p, [-p[0], p[1], p[2]]]
        })
        .collect();
    for pair in [(0, 1), (2, 3)] {
        let pose = s.part_poses[pair.0];
        let posed = pose.apply(&s.part_pcs[pair.0]);
        let mirrored: Vec<[f32; 3]> = posed.iter().map(|p| [-p[0], p[1], p[2]]).collect();
        s.part_poses[pair.1] = Pose::IDENTITY;
        s.part_pcs[pair.1] = mirrored;
    }
    s.part_pcs[4] = sym_cloud;
    s.part_poses[4] = Pose::IDENTITY;
    let shapes = vec![s];
    let sample = Sample {
        shape: 0,
        missing: vec![1],
        toolkit: vec![
            Candidate {
                shape: 0,
                part: 1,
                correct: true,
            },
            Candidate {
                shape: 0,
                part: 4,
                correct: false,
            },
        ],
    };
    let batch = Batch::collate(&shapes, &[sample]);
    let matches = fit_model::matcher::match_batch(&batch, &identity_poses(&batch), N);
    let out = perfect_output(&batch, &matches, &device);
    let l = LossConfig::default().forward(&out, &batch, &matches);
    assert!(l.terms.symmetry < 1e-8, "{:?}", l.terms);
    // Moving the placed part breaks the symmetry.
    let moved = FitOutput {
        poses: out.poses.clone().add_scalar(0.05),
        ..out
    };
    assert!(
        LossConfig::default()
            .forward(&moved, &batch, &matches)
            .terms
            .symmetry
            > 1e-4
    );
}

#[test]
fn overfits_one_small_batch() {
    // Every term on its own, not only the total (which L_c alone could bring down): a model
    // that can learn the task must memorise one fixed batch in every term.
    let device = Device::default().autodiff();
    device.seed(3);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 5));
    let mut model = FitConfig {
        dropout: 0.0,
        ..small_config()
    }
    .init(&device);
    let mut optim = AdamWConfig::new().init();
    let loss = LossConfig::default();
    let input = FitInput::from_batch(&batch, &device);
    let mut first = None;
    let mut last = fit_model::loss::LossTerms::default();
    for _ in 0..300 {
        let out = model.forward(&input);
        let matches = fit_model::matcher::match_output(&batch, &out, N);
        let l = loss.forward(&out, &batch, &matches);
        first.get_or_insert(l.terms);
        last = l.terms;
        let grads = GradientsParams::from_grads(l.total.backward(), &model);
        model = optim.step(1e-3, model, grads);
    }
    let first = first.unwrap();
    for (name, a, b) in [
        ("total", first.total, last.total),
        ("L_c", first.classification, last.classification),
        ("L_t", first.translation, last.translation),
        ("L_r", first.rotation, last.rotation),
        ("L_s", first.shape, last.shape),
    ] {
        assert!(
            b < a / 20.0,
            "{name}: {a} → {b} (all terms: {first:?} → {last:?})"
        );
    }
}

#[test]
fn learns_fresh_samples_of_a_few_shapes() {
    // Fresh missing parts and toolkits (the shapes' own parts) at every step over three shapes
    // (the "few shapes" overfit of docs/training.md), then judged on samples it has not seen.
    // Chance picks a right part about once in four here (measured at initialisation: 0.21),
    // and a translation that ignores the input leaves L_t near its first value.
    let device = Device::default().autodiff();
    device.seed(4);
    let shapes = shapes();
    let mut model = FitConfig {
        dropout: 0.0,
        ..small_config()
    }
    .init(&device);
    let mut optim = AdamWConfig::new().init();
    let loss = LossConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let all: Vec<usize> = (0..shapes.len()).collect();
    let fresh = |rng: &mut ChaCha8Rng| {
        let s = fit_data::toolkit::training_samples(&shapes, &all, 1, 0, rng);
        Batch::collate(&shapes, &s)
    };
    let judge = |model: &fit_model::Model, rng: &mut ChaCha8Rng| {
        let (mut right, mut n, mut lt) = (0usize, 0usize, 0.0);
        for _ in 0..8 {
            let batch = fresh(rng);
            let out = model.forward(&FitInput::from_batch(&batch, &device));
            let scores = host(out.scores());
            let c = batch.max_candidates;
            for b in 0..batch.size {
                let best = (0..c)
                    .filter(|&j| batch.cand_mask[b * c + j] > 0.5)
                    .max_by(|&x, &y| scores[b * c + x].total_cmp(&scores[b * c + y]))
                    .unwrap();
                right += (batch.cand_correct[b * c + best] > 0.5) as usize;
                n += 1;
            }
            let matches = fit_model::matcher::match_output(&batch, &out, N);
            lt += loss.forward(&out, &batch, &matches).terms.translation / 8.0;
        }
        (right as f64 / n as f64, lt)
    };
    let (ma0, lt0) = judge(&model, &mut ChaCha8Rng::seed_from_u64(100));
    for _ in 0..400 {
        let batch = fresh(&mut rng);
        let out = model.forward(&FitInput::from_batch(&batch, &device));
        let matches = fit_model::matcher::match_output(&batch, &out, N);
        let l = loss.forward(&out, &batch, &matches);
        let grads = GradientsParams::from_grads(l.total.backward(), &model);
        model = optim.step(1e-3, model, grads);
    }
    let (ma, lt) = judge(&model, &mut ChaCha8Rng::seed_from_u64(100));
    assert!(ma >= 0.8, "selection {ma0:.2} → {ma:.2}");
    assert!(lt < lt0 / 5.0, "L_t {lt0:.4} → {lt:.4}");
}

#[test]
fn matching_follows_predicted_poses_among_eligible_candidates() {
    // Shape with two identical legs (class 0) and a seat (class 1); leg 0 is missing, and the
    // toolkit holds leg 0 itself, leg 1 (identical) and the seat.
    let shapes = vec![shape(11, &[0, 0, 1])];
    let toolkit = vec![
        Candidate {
            shape: 0,
            part: 2,
            correct: false,
        },
        Candidate {
            shape: 0,
            part: 1,
            correct: true,
        },
        Candidate {
            shape: 0,
            part: 0,
            correct: true,
        },
    ];
    let batch = Batch::collate(
        &shapes,
        &[Sample {
            shape: 0,
            missing: vec![0],
            toolkit,
        }],
    );
    let gt = shapes[0].part_poses[0].to_array();
    let far = [5.0f32, 5.0, 5.0, 1.0, 0.0, 0.0, 0.0];
    // The seat placed exactly at the missing leg's pose is still ineligible; of the two legs,
    // the one placed at the missing leg's pose is matched, whichever it is.
    let poses = [gt, gt, far].concat();
    assert_eq!(
        fit_model::matcher::match_batch(&batch, &poses, N),
        vec![vec![1]]
    );
    let poses = [gt, far, gt].concat();
    assert_eq!(
        fit_model::matcher::match_batch(&batch, &poses, N),
        vec![vec![2]]
    );
}
