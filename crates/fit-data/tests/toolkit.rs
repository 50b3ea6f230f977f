//! Toolkit and combination properties on hand-made shapes.

use std::collections::HashSet;

use fit_data::batch::Batch;
use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A shape whose parts have the given geometric classes (points encode shape and part).
fn shape(id: usize, classes: &[i64]) -> PreparedShape {
    let p = classes.len();
    PreparedShape {
        id: format!("s{id}"),
        part_pcs: (0..p)
            .map(|i| {
                vec![
                    [id as f32, i as f32, 0.0],
                    [id as f32, i as f32, 1.0 + classes[i] as f32],
                ]
            })
            .collect(),
        part_poses: (0..p)
            .map(|i| Pose {
                t: [i as f32, 0.0, 0.0],
                ..Pose::IDENTITY
            })
            .collect(),
        part_ids: classes.to_vec(),
        geo_part_ids: classes.to_vec(),
        contact_points: vec![0.0; p * p * 4],
        sym_plane: [1.0, 0.0, 0.0, 0.0],
        normalisation: [0.0, 0.0, 0.0, 1.0],
    }
}

/// A chair-like shape: 4 legs (class 0), seat (1), back (2), 2 arms (3), 2 bars (4).
fn chairs(n: usize) -> Vec<PreparedShape> {
    (0..n)
        .map(|i| shape(i, &[0, 0, 0, 0, 1, 2, 3, 3, 4, 4]))
        .collect()
}

#[test]
fn combination_counts() {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert_eq!(missing_combinations(10, 1, 500, &mut rng).len(), 10);
    assert_eq!(missing_combinations(20, 2, 500, &mut rng).len(), 190);
    assert_eq!(missing_combinations(6, 3, 500, &mut rng).len(), 20);
    assert_eq!(
        missing_combinations(12, 5, 500, &mut rng).len(),
        500,
        "C(12,5) = 792 is capped"
    );
    assert_eq!(missing_combinations(20, 3, 500, &mut rng).len(), 500);
    assert!(
        missing_combinations(3, 3, 500, &mut rng).is_empty(),
        "no given part left"
    );
    assert_eq!(binomial(20, 5), 15504);
    let all = missing_combinations(12, 5, 500, &mut rng);
    let distinct: HashSet<_> = all.iter().cloned().collect();
    assert_eq!(distinct.len(), 500);
    assert!(
        all.iter()
            .all(|c| c.len() == 5 && c.windows(2).all(|w| w[0] < w[1]) && c[4] < 12)
    );
    // Enumeration is complete and lexicographic.
    assert_eq!(
        missing_combinations(4, 2, 500, &mut rng),
        vec![
            vec![0, 1],
            vec![0, 2],
            vec![0, 3],
            vec![1, 2],
            vec![1, 3],
            vec![2, 3]
        ]
    );
    // Seeded: the same generator state gives the same capped subset.
    let a = missing_combinations(15, 4, 500, &mut ChaCha8Rng::seed_from_u64(3));
    let b = missing_combinations(15, 4, 500, &mut ChaCha8Rng::seed_from_u64(3));
    assert_eq!(a, b);
}

#[test]
fn original_and_blended_toolkits_hold_the_missing_parts_and_have_their_sizes() {
    let shapes = chairs(4);
    for kind in [ToolkitKind::Original, ToolkitKind::Blended] {
        for k in [1, 2, 3, 5] {
            let samples = eval_samples(&shapes, k, kind, 7);
            assert!(!samples.is_empty());
            for s in &samples {
                let size = if kind == ToolkitKind::Original {
                    10
                } else {
                    30
                };
                assert_eq!(s.toolkit.len(), size, "{kind:?} k={k}");
                for &m in &s.missing {
                    assert!(
                        s.toolkit
                            .iter()
                            .any(|c| c.shape == s.shape && c.part == m && c.correct),
                        "missing part {m} absent"
                    );
                }
                // The assembly's own candidates are its given parts, and each missing part once.
                for m in &s.missing {
                    assert_eq!(
                        s.toolkit
                            .iter()
                            .filter(|c| c.shape == s.shape && c.part == *m)
                            .count(),
                        1
                    );
                }
                for c in &s.toolkit {
                    let same_class = shapes[c.shape].geo_part_ids[c.part];
                    let should = c.shape == s.shape
                        && s.missing
                            .iter()
                            .any(|&m| shapes[s.shape].geo_part_ids[m] == same_class);
                    assert_eq!(c.correct, should);
                }
                if kind == ToolkitKind::Blended {
                    let neg = negative_of(s.shape, shapes.len());
                    let from_neg = s.toolkit.iter().filter(|c| c.shape == neg).count();
                    assert_eq!(from_neg, 20, "20 from the previous assembly");
                    assert!(
                        s.toolkit
                            .iter()
                            .all(|c| c.shape == s.shape || c.shape == neg)
                    );
                    assert!(
                        s.toolkit
                            .iter()
                            .filter(|c| c.shape == neg)
                            .all(|c| !c.correct)
                    );
                }
            }
        }
    }
    assert_eq!(negative_of(0, 4), 3);
    assert_eq!(negative_of(2, 4), 1);
}

#[test]
fn sampling_is_class_balanced_and_falls_back_to_replacement() {
    // Pool: 6 legs, 1 seat, 1 back. Drawing 3 must take one of each class.
    let pool: Vec<(i64, usize)> = [0, 0, 0, 0, 0, 0, 1, 2].iter().copied().zip(0..).collect();
    for seed in 0..20 {
        let got = balanced_sample(&pool, 3, &mut ChaCha8Rng::seed_from_u64(seed));
        let classes: HashSet<i64> = got.iter().map(|&i| pool[i].0).collect();
        assert_eq!(classes.len(), 3, "seed {seed}: {got:?}");
    }
    // 8 items, 20 asked: every item at least twice, none more than three times.
    let got = balanced_sample(&pool, 20, &mut ChaCha8Rng::seed_from_u64(1));
    assert_eq!(got.len(), 20);
    for i in 0..8 {
        let c = got.iter().filter(|&&x| x == i).count();
        assert!((2..=3).contains(&c), "item {i} drawn {c} times");
    }
    assert!(balanced_sample::<i64, usize>(&[], 5, &mut ChaCha8Rng::seed_from_u64(1)).is_empty());
}

#[test]
fn samples_are_seeded_and_deterministic() {
    let shapes = chairs(3);
    assert_eq!(
        eval_samples(&shapes, 2, ToolkitKind::Blended, 1),
        eval_samples(&shapes, 2, ToolkitKind::Blended, 1)
    );
    assert_ne!(
        eval_samples(&shapes, 2, ToolkitKind::Blended, 1),
        eval_samples(&shapes, 2, ToolkitKind::Blended, 2)
    );
    let a = training_samples(
        &shapes,
        &[0, 1, 2],
        3,
        20,
        &mut ChaCha8Rng::seed_from_u64(4),
    );
    let b = training_samples(
        &shapes,
        &[0, 1, 2],
        3,
        20,
        &mut ChaCha8Rng::seed_from_u64(4),
    );
    assert_eq!(a, b);
    for s in &a {
        assert!((1..=3).contains(&s.missing.len()));
        let k = s.missing.len();
        assert_eq!(s.toolkit.len(), k + (10 - k) + 20);
        assert!(
            s.toolkit
                .iter()
                .filter(|c| c.shape != s.shape)
                .all(|c| !c.correct)
        );
    }
    // A batch of one shape has no other shapes to draw from: the toolkit is just M = 10.
    let lone = training_samples(&shapes, &[1], 1, 20, &mut ChaCha8Rng::seed_from_u64(4));
    assert_eq!(lone[0].toolkit.len(), 10);
}

#[test]
fn batches_pad_to_the_largest_set_with_masks() {
    let shapes = vec![shape(0, &[0, 0, 1]), shape(1, &[0, 0, 0, 0, 1, 2, 2])];
    let samples = vec![
        Sample {
            shape: 0,
            missing: vec![2],
            toolkit: vec![Candidate {
                shape: 0,
                part: 2,
                correct: true,
            }],
        },
        Sample {
            shape: 1,
            missing: vec![0, 5],
            toolkit: vec![
                Candidate {
                    shape: 1,
                    part: 5,
                    correct: true,
                },
                Candidate {
                    shape: 0,
                    part: 1,
                    correct: false,
                },
                Candidate {
                    shape: 1,
                    part: 0,
                    correct: true,
                },
            ],
        },
    ];
    let b = Batch::collate(&shapes, &samples);
    assert_eq!(
        (
            b.size,
            b.points,
            b.max_given,
            b.max_candidates,
            b.max_missing
        ),
        (2, 2, 5, 3, 2)
    );
    assert_eq!(
        b.given_mask,
        vec![1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    );
    assert_eq!(b.cand_mask, vec![1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
    assert_eq!(b.cand_correct, vec![1.0, 0.0, 0.0, 1.0, 0.0, 1.0]);
    assert_eq!(b.missing_mask, vec![1.0, 0.0, 1.0, 1.0]);
    // Given parts are posed: part 1 of shape 0 is translated by x = 1.
    let n = b.points;
    let slot = 1; // sample 0, given index 1 = part 1
    assert_eq!(
        &b.given_points[slot * n * 3..slot * n * 3 + 3],
        &[1.0, 1.0, 0.0]
    );
    // Padded poses are identities, real ones the ground truth.
    assert_eq!(
        &b.given_poses[2 * 7..3 * 7],
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(&b.missing_poses[2 * 7..2 * 7 + 1], &[0.0]);
    assert_eq!(&b.missing_poses[3 * 7..3 * 7 + 1], &[5.0]);
    // Candidates are canonical: shape 1 part 5 has points (1, 5, *).
    assert_eq!(&b.cand_points[(3 * n) * 3..(3 * n) * 3 + 2], &[1.0, 5.0]);
    // Positional indices from geometry: shape 1's given parts 1,2,3 (legs) share a class.
    assert_eq!(&b.given_inter[5..10], &[0, 0, 0, 1, 2]);
    assert_eq!(&b.given_intra[5..10], &[0, 1, 2, 0, 0]);
    // Candidates share the class of the given parts they are identical to, and count them.
    assert_eq!(&b.cand_inter[3..6], &[2, 0, 0]);
    assert_eq!(&b.cand_intra[3..6], &[1, 3, 4]);
    assert_eq!(&b.cand_class[3..6], &[2, -1, 0]);
    assert_eq!(&b.missing_class[2..4], &[0, 2]);
}

/// `MissingDraw::Classes` draws each geometric class equally often (k = 1), where
/// `MissingDraw::Parts` draws each part equally often; k > 1 gives distinct parts either way.
#[test]
fn class_balanced_draw_misses_each_class_equally_often() {
    // Classes 0 (4 legs), 1 (seat), 2 (back), 3 (2 arms), 4 (2 bars): 10 parts, 5 classes.
    let shapes = chairs(1);
    let geo = &shapes[0].geo_part_ids;
    let count = |draw: MissingDraw| {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut per_class = [0usize; 5];
        for _ in 0..2000 {
            let d = TrainingDraw {
                missing: draw,
                ..TrainingDraw::paper(1, 0)
            };
            let s = training_samples_with(&shapes, &[0], &d, &mut rng);
            per_class[geo[s[0].missing[0]] as usize] += 1;
        }
        per_class
    };
    // Expected 400 per class (sd 18); by parts the legs get 800 and the seat 200.
    for n in count(MissingDraw::Classes) {
        assert!(
            (320..=480).contains(&n),
            "{:?}",
            count(MissingDraw::Classes)
        );
    }
    let parts = count(MissingDraw::Parts);
    assert!(parts[0] > 700 && parts[1] < 280, "{parts:?}");
    // Half and half: legs (4 of 10 parts, 1 of 5 classes) about 600, the seat about 300.
    let mixed = count(MissingDraw::Mixed);
    assert!((520..=680).contains(&mixed[0]), "{mixed:?}");
    assert!((240..=360).contains(&mixed[1]), "{mixed:?}");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let d = TrainingDraw {
        missing: MissingDraw::Classes,
        ..TrainingDraw::paper(5, 0)
    };
    for s in training_samples_with(&shapes, &[0], &d, &mut rng) {
        let distinct: HashSet<usize> = s.missing.iter().copied().collect();
        assert_eq!(distinct.len(), s.missing.len());
        assert!(s.missing.windows(2).all(|w| w[0] < w[1]));
    }
    // The paper's draw is what `training_samples` does, call for call.
    let a = training_samples(&shapes, &[0], 3, 0, &mut ChaCha8Rng::seed_from_u64(5));
    let b = training_samples_with(
        &shapes,
        &[0],
        &TrainingDraw::paper(3, 0),
        &mut ChaCha8Rng::seed_from_u64(5),
    );
    assert_eq!(a, b);
}

/// `NegativeSource::OneShape` takes every foreign part of a sample from one other assembly of
/// the batch; `Batch` pools them over all of them.
#[test]
fn one_shape_negatives_come_from_a_single_other_assembly() {
    let shapes = chairs(6);
    let batch: Vec<usize> = (0..6).collect();
    let sources = |source: NegativeSource| {
        let d = TrainingDraw {
            source,
            ..TrainingDraw::paper(1, 20)
        };
        training_samples_with(&shapes, &batch, &d, &mut ChaCha8Rng::seed_from_u64(2))
            .iter()
            .map(|s| {
                let foreign: HashSet<usize> = s
                    .toolkit
                    .iter()
                    .filter(|c| c.shape != s.shape)
                    .map(|c| c.shape)
                    .collect();
                assert_eq!(s.toolkit.iter().filter(|c| c.shape != s.shape).count(), 20);
                foreign.len()
            })
            .collect::<Vec<_>>()
    };
    assert!(sources(NegativeSource::OneShape).iter().all(|&n| n == 1));
    assert!(sources(NegativeSource::Batch).iter().all(|&n| n > 1));
}

/// `no_negatives_share` gives that share of the samples a toolkit of own parts only, the
/// original test toolkit's 10; the rest keep their 20 foreign parts. At 0 (the paper) no sample
/// loses them.
#[test]
fn no_negatives_share_gives_that_share_original_sized_toolkits() {
    let shapes = chairs(6);
    let batch: Vec<usize> = (0..6).collect();
    let draw = |share: f64, seed: u64| {
        let d = TrainingDraw {
            no_negatives_share: share,
            ..TrainingDraw::paper(1, 20)
        };
        training_samples_with(&shapes, &batch, &d, &mut ChaCha8Rng::seed_from_u64(seed))
    };
    let own_only = |share: f64| {
        let mut count = 0;
        for seed in 0..200 {
            for s in draw(share, seed) {
                let foreign = s.toolkit.iter().filter(|c| c.shape != s.shape).count();
                assert!(foreign == 0 || foreign == 20, "{foreign} foreign parts");
                assert_eq!(s.toolkit.len(), if foreign == 0 { 10 } else { 30 });
                count += usize::from(foreign == 0);
            }
        }
        count
    };
    assert_eq!(own_only(0.0), 0);
    assert_eq!(own_only(1.0), 1200);
    // 1 200 samples at ½: sd 17, so 540..=660 is beyond 3.5 sd either way.
    let half = own_only(0.5);
    assert!((540..=660).contains(&half), "{half}");
}

/// `no_copies_share` gives that share of the samples (all keep their foreign parts here) a
/// toolkit of the missing parts and foreign parts only: no copy of a given part.
#[test]
fn no_copies_share_drops_the_given_parts_copies() {
    let shapes = chairs(6);
    let batch: Vec<usize> = (0..6).collect();
    let count = |share: f64| {
        let d = TrainingDraw {
            no_copies_share: share,
            ..TrainingDraw::paper(1, 20)
        };
        let mut without = 0;
        for seed in 0..200 {
            let samples =
                training_samples_with(&shapes, &batch, &d, &mut ChaCha8Rng::seed_from_u64(seed));
            for s in samples {
                let own: Vec<_> = s.toolkit.iter().filter(|c| c.shape == s.shape).collect();
                let foreign = s.toolkit.len() - own.len();
                assert_eq!(foreign, 20);
                // Own parts are either the missing one alone or the missing one and 9 copies.
                assert!(own.len() == 1 || own.len() == 10, "{} own parts", own.len());
                assert!(own.iter().any(|c| s.missing.contains(&c.part)));
                without += usize::from(own.len() == 1);
            }
        }
        without
    };
    assert_eq!(count(0.0), 0);
    assert_eq!(count(1.0), 1200);
    let half = count(0.5);
    assert!((540..=660).contains(&half), "{half}");
}

/// The box toolkit: the missing parts, then up to `10 − k` distinct parts of the negative
/// assembly and none of the assembly's other parts.
#[test]
fn box_toolkits_hold_the_missing_parts_and_foreign_parts_only() {
    let shapes = chairs(4);
    for k in 1..=2 {
        let samples = eval_samples(&shapes, k, ToolkitKind::Box, 0);
        assert!(!samples.is_empty());
        for s in samples {
            let neg = negative_of(s.shape, shapes.len());
            // Distinct parts: the negative's parts once each, up to 10 − k of them.
            let foreign = shapes[neg].num_parts().min(10 - k);
            assert_eq!(s.toolkit.len(), k + foreign);
            let mut seen = HashSet::new();
            assert!(s.toolkit.iter().all(|c| seen.insert((c.shape, c.part))));
            for c in &s.toolkit {
                if c.shape == s.shape {
                    assert!(s.missing.contains(&c.part) && c.correct);
                } else {
                    assert_eq!(c.shape, neg);
                    assert!(!c.correct);
                }
            }
            assert_eq!(s.toolkit.iter().filter(|c| c.shape == s.shape).count(), k);
        }
    }
    assert_eq!("box".parse::<ToolkitKind>().unwrap(), ToolkitKind::Box);
}

/// `distinct` draws no part twice: a toolkit is then the missing parts, at most each given part
/// once and at most each foreign part once; without it (the paper) small pools repeat.
#[test]
fn distinct_draws_repeat_no_part() {
    let shapes = chairs(6);
    let batch: Vec<usize> = (0..6).collect();
    for distinct in [false, true] {
        let d = TrainingDraw {
            distinct,
            source: NegativeSource::OneShape,
            ..TrainingDraw::paper(1, 20)
        };
        let mut repeats = 0;
        for seed in 0..20 {
            for s in
                training_samples_with(&shapes, &batch, &d, &mut ChaCha8Rng::seed_from_u64(seed))
            {
                let mut seen = HashSet::new();
                repeats += s
                    .toolkit
                    .iter()
                    .filter(|c| !seen.insert((c.shape, c.part)))
                    .count();
                let n = shapes[s.shape].num_parts();
                if distinct {
                    let other = s.toolkit.iter().find(|c| c.shape != s.shape).unwrap().shape;
                    assert_eq!(s.toolkit.len(), n + shapes[other].num_parts().min(20));
                }
            }
        }
        assert_eq!(
            repeats == 0,
            distinct,
            "{repeats} repeated parts (distinct = {distinct})"
        );
    }
}
