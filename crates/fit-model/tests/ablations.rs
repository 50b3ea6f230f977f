//! Each ablation switch of the paper's Tables 4–7 and Fig. 3(a) does what it claims.

use burn::module::Module;
use burn::prelude::*;

use fit_data::batch::Batch;
use fit_model::fit::PoseConcat;
use fit_model::loss::{Labels, bce_with_logits};
use fit_model::{FitConfig, FitInput, LossConfig};

mod common;
use common::{N, host, samples, shapes, small_config};

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Table 4: perturbing only the given parts' pose inputs (not their clouds) changes the memory
/// exactly when pose concatenation is on, wherever it is.
#[test]
fn pose_concatenation_is_the_only_path_of_the_pose_input() {
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 1));
    let mut moved = batch.clone();
    moved
        .given_poses
        .iter_mut()
        .enumerate()
        .for_each(|(i, x)| *x += 0.3 + 0.01 * (i % 7) as f32);
    for mode in [
        PoseConcat::None,
        PoseConcat::Encoder,
        PoseConcat::Memory,
        PoseConcat::Both,
    ] {
        let device = Device::default();
        device.seed(0);
        let model = FitConfig {
            pose_concat: mode,
            dropout: 0.0,
            ..small_config()
        }
        .init(&device);
        let a = host(model.forward(&FitInput::from_batch(&batch, &device)).memory);
        let b = host(model.forward(&FitInput::from_batch(&moved, &device)).memory);
        let d = max_abs_diff(&a, &b);
        if mode == PoseConcat::None {
            assert_eq!(d, 0.0, "{mode:?}: the memory moved with the poses");
        } else {
            assert!(d > 1e-3, "{mode:?}: the memory ignores the poses ({d})");
        }
    }
}

/// Fig. 3(a): without the decoder's self-attention a candidate's outputs do not depend on the
/// other candidates; with it they do.
#[test]
fn decoder_self_attention_switch_decides_whether_candidates_see_each_other() {
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 2));
    // Replace candidate slot 1 of sample 0 by a different cloud; watch candidate 0 of sample 0.
    let mut other = batch.clone();
    other.cand_points[N * 3..2 * N * 3]
        .iter_mut()
        .for_each(|x| *x = *x * 1.7 + 0.2);
    for self_attention in [false, true] {
        let device = Device::default();
        device.seed(0);
        let model = FitConfig {
            decoder_self_attention: self_attention,
            dropout: 0.0,
            ..small_config()
        }
        .init(&device);
        let run = |b: &Batch| {
            let o = model.forward(&FitInput::from_batch(b, &device));
            let mut v = host(o.logits)[..1].to_vec();
            v.extend_from_slice(&host(o.poses)[..7]);
            v
        };
        let d = max_abs_diff(&run(&batch), &run(&other));
        if self_attention {
            assert!(
                d > 1e-4,
                "with self-attention, candidate 0 ignores candidate 1 ({d})"
            );
        } else {
            assert!(
                d < 1e-6,
                "without self-attention, candidate 0 depends on candidate 1 ({d})"
            );
        }
    }
}

/// Table 7: each encoder / decoder layer adds the same number of parameters.
#[test]
fn layer_counts_set_the_depths() {
    let device = Device::default();
    let count = |e: usize, d: usize| {
        FitConfig {
            encoder_layers: e,
            decoder_layers: d,
            ..small_config()
        }
        .init(&device)
        .num_params()
    };
    let (base, enc, dec) = (count(1, 1), count(2, 1), count(1, 2));
    assert!(enc > base && dec > base);
    for n in 1..=6 {
        assert_eq!(
            count(n, 1),
            base + (n - 1) * (enc - base),
            "encoder layers {n}"
        );
        assert_eq!(
            count(1, n),
            base + (n - 1) * (dec - base),
            "decoder layers {n}"
        );
    }
}

/// Table 5: the total is the weighted sum of the terms, and a zero weight drops its term (it is
/// reported as 0 and the rest is unchanged).
#[test]
fn loss_weights_switch_terms() {
    let device = Device::default();
    device.seed(0);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 3));
    let model = FitConfig {
        dropout: 0.0,
        ..small_config()
    }
    .init(&device);
    let out = model.forward(&FitInput::from_batch(&batch, &device));
    let matches = fit_model::matcher::match_output(&batch, &out, N);
    let full = LossConfig::default();
    let t = full.forward(&out, &batch, &matches).terms;
    let weighted = full.classification * t.classification
        + full.translation * t.translation
        + full.rotation * t.rotation
        + full.shape * t.shape
        + full.symmetry * t.symmetry;
    assert!(
        (t.total - weighted).abs() < 1e-5 * weighted.max(1.0),
        "{t:?}"
    );
    assert!(
        [
            t.classification,
            t.translation,
            t.rotation,
            t.shape,
            t.symmetry
        ]
        .iter()
        .all(|&x| x > 0.0),
        "{t:?}"
    );
    let off = |cfg: LossConfig| cfg.forward(&out, &batch, &matches).terms;
    let no_t = off(LossConfig {
        translation: 0.0,
        ..full.clone()
    });
    assert_eq!(no_t.translation, 0.0);
    assert!((no_t.total - (t.total - full.translation * t.translation)).abs() < 1e-5);
    let no_sym = off(LossConfig {
        symmetry: 0.0,
        ..full.clone()
    });
    assert_eq!(no_sym.symmetry, 0.0);
    assert!((no_sym.shape - t.shape).abs() < 1e-9);
    // "Part match" only (Table 6): no pose term at all.
    let part_match = off(LossConfig {
        translation: 0.0,
        rotation: 0.0,
        shape: 0.0,
        symmetry: 0.0,
        ..full.clone()
    });
    assert_eq!(
        (
            part_match.translation,
            part_match.rotation,
            part_match.shape,
            part_match.symmetry
        ),
        (0.0, 0.0, 0.0, 0.0)
    );
    assert!((part_match.total - t.classification).abs() < 1e-6);
}

/// Table 6: bipartite labels mark one matched candidate per missing part; all-correct labels
/// mark every correct candidate. Checked against BCE with the labels built by hand.
#[test]
fn label_switch_changes_which_candidates_are_positive() {
    let device = Device::default();
    device.seed(0);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 4));
    let (b, c) = (batch.size, batch.max_candidates);
    let correct: f32 = batch.cand_correct.iter().sum();
    let missing: f32 = batch.missing_mask.iter().sum();
    assert!(
        correct > missing,
        "the test batch needs interchangeable parts"
    );
    let model = small_config().init(&device);
    let out = model.forward(&FitInput::from_batch(&batch, &device));
    let matches = fit_model::matcher::match_output(&batch, &out, N);
    let mut bipartite = vec![0.0f32; b * c];
    for (bi, m) in matches.iter().enumerate() {
        m.iter().for_each(|&j| bipartite[bi * c + j] = 1.0);
    }
    let bce = |labels: &[f32]| {
        let t = |v: &[f32]| {
            Tensor::<2>::from_data(burn::tensor::TensorData::new(v.to_vec(), [b, c]), &device)
        };
        host(bce_with_logits(
            out.logits.clone(),
            t(labels),
            t(&batch.cand_mask),
        ))[0] as f64
    };
    let only_c = LossConfig {
        translation: 0.0,
        rotation: 0.0,
        shape: 0.0,
        symmetry: 0.0,
        ..LossConfig::default()
    };
    let l_bip = only_c.forward(&out, &batch, &matches).terms.classification;
    let l_all = LossConfig {
        labels: Labels::AllCorrect,
        ..only_c
    }
    .forward(&out, &batch, &matches)
    .terms
    .classification;
    assert!((l_bip - bce(&bipartite)).abs() < 1e-6, "{l_bip}");
    assert!((l_all - bce(&batch.cand_correct)).abs() < 1e-6, "{l_all}");
    assert!((l_bip - l_all).abs() > 1e-6);
}

/// L_rank, recomputed on the host: for every real missing part, `−log` of its matched
/// candidate's softmax share among the sample's real candidates, the other matched and the
/// other correct candidates left out; mean over the missing parts.
#[test]
fn ranking_term_is_the_listwise_cross_entropy_of_the_matched_candidates() {
    let device = Device::default();
    device.seed(0);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 4));
    let c = batch.max_candidates;
    let model = small_config().init(&device);
    let out = model.forward(&FitInput::from_batch(&batch, &device));
    let matches = fit_model::matcher::match_output(&batch, &out, N);
    assert!(
        matches.iter().any(|m| m.len() > 1),
        "the test batch needs k > 1"
    );
    let z = host(out.logits.clone());
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (bi, m) in matches.iter().enumerate() {
        for &j in m {
            let allowed: Vec<usize> = (0..c)
                .filter(|&i| {
                    let positive = m.contains(&i) || batch.cand_correct[bi * c + i] > 0.5;
                    batch.cand_mask[bi * c + i] > 0.5 && (i == j || !positive)
                })
                .collect();
            let denom: f64 = allowed.iter().map(|&i| (z[bi * c + i] as f64).exp()).sum();
            sum += denom.ln() - z[bi * c + j] as f64;
            n += 1;
        }
    }
    let expected = sum / n as f64;
    let only_rank = LossConfig {
        classification: 0.0,
        translation: 0.0,
        rotation: 0.0,
        shape: 0.0,
        symmetry: 0.0,
        ranking: 1.0,
        ..LossConfig::default()
    };
    let terms = only_rank.forward(&out, &batch, &matches).terms;
    assert!(
        (terms.ranking - expected).abs() < 1e-4,
        "{} vs {expected}",
        terms.ranking
    );
    assert!((terms.total - expected).abs() < 1e-4);
    assert!(
        expected > 0.1,
        "an untrained model is far from a perfect ranking"
    );
}

/// L_R (`loss.rotation_matrix`): the squared Frobenius distance between the matched
/// candidates' predicted rotation matrices and the missing parts' true ones, mean over the
/// missing parts — recomputed on the host from the poses (quaternions → matrices by
/// `fit_data::geometry`), and 8 for a half-turn.
#[test]
fn rotation_matrix_term_is_the_frobenius_distance_of_the_matched_rotations() {
    use fit_data::geometry::Pose;
    let device = Device::default();
    device.seed(0);
    let shapes = shapes();
    let batch = Batch::collate(&shapes, &samples(&shapes, 4));
    let (c, k) = (batch.max_candidates, batch.max_missing);
    let model = small_config().init(&device);
    let out = model.forward(&FitInput::from_batch(&batch, &device));
    let matches = fit_model::matcher::match_output(&batch, &out, N);
    let poses = host(out.poses.clone());
    let frobenius = |a: &Pose, b: &Pose| -> f64 {
        let (ra, rb) = (a.rotation(), b.rotation());
        (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| (ra[(i, j)] - rb[(i, j)]).powi(2))
            .sum()
    };
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (bi, m) in matches.iter().enumerate() {
        let real = (0..k).filter(|&s| batch.missing_mask[bi * k + s] > 0.5);
        for (slot, &j) in real.zip(m) {
            let pred = Pose::from_array(&poses[(bi * c + j) * 7..(bi * c + j) * 7 + 7]);
            let gt = Pose::from_array(
                &batch.missing_poses[(bi * k + slot) * 7..(bi * k + slot) * 7 + 7],
            );
            sum += frobenius(&pred, &gt);
            n += 1;
        }
    }
    let expected = sum / n as f64;
    let only = LossConfig {
        classification: 0.0,
        translation: 0.0,
        rotation: 0.0,
        shape: 0.0,
        symmetry: 0.0,
        rotation_matrix: 1.0,
        ..LossConfig::default()
    };
    let terms = only.forward(&out, &batch, &matches).terms;
    assert!(
        (terms.rotation_matrix - expected).abs() < 1e-3 * expected.max(1.0),
        "{} vs {expected}",
        terms.rotation_matrix
    );
    assert!((terms.total - expected).abs() < 1e-3 * expected.max(1.0));
    // A half-turn about z: R − I = diag(−2, −2, 0).
    let half_turn = Pose::from_array(&[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let identity = Pose::from_array(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert!((frobenius(&half_turn, &identity) - 8.0).abs() < 1e-9);
}
