//! The evaluation metrics of one sample (paper "Evaluation Metrics", Eq. 10–11), exactly as
//! `docs/metrics.md` defines them:
//!
//! - **Selection**: the k candidates with the highest scores (ties: lower toolkit index).
//! - **MA** = c / k, c = missing parts covered by selected candidates of the same assembly and
//!   the same geometric class, counted as a multiset (two selected legs cover at most two
//!   missing legs). Candidates from other shapes are never correct.
//! - **Pairing** for PA and CA: Kuhn–Munkres between the selected candidates at their predicted
//!   poses and the missing parts at their ground-truth poses, cost = Chamfer of the posed clouds.
//! - **SCD**: Chamfer between the completed shape (given parts at ground truth + selected
//!   candidates at predicted poses) and the ground-truth shape.
//! - **SCD of the added parts** (`scd_added`): the same Chamfer between the selected candidates
//!   at their predicted poses and the true missing parts alone, without the given parts that
//!   dilute SCD.
//! - **PA**: share of missing parts whose paired candidate is within Chamfer 0.01.
//! - **CA**: over the contact pairs {i, j} with at least one missing part, the share with
//!   ‖T_i(c_ij) − T_j(c_ji)‖² < 0.01, T being the predicted pose (of the paired candidate) for a
//!   missing part and the ground truth for a given one; samples without such a pair have no CA.
//!
//! Chamfer: squared distances, mean per direction, summed (see `fit_data::chamfer`).

use std::collections::HashMap;

use fit_data::chamfer::{chamfers_with_shared_near, mean_nearest, nearest_both};
use fit_data::geometry::{Pose, dist2};
use fit_data::nn::PartsIndex;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::Sample;
use serde::{Deserialize, Serialize};

/// τ_p of Eq. 10.
pub const PART_THRESHOLD: f64 = 0.01;
/// τ_c of Eq. 11.
pub const CONTACT_THRESHOLD: f32 = 0.01;

/// One sample's metrics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleMetrics {
    /// Match accuracy.
    pub ma: f64,
    /// Shape Chamfer distance.
    pub scd: f64,
    /// Shape Chamfer distance of unsquared distances (the paper's scale; docs/metrics.md).
    #[serde(default = "nan")]
    pub scd_l1: f64,
    /// Chamfer between the added parts and the true missing parts alone.
    pub scd_added: f64,
    /// Part accuracy.
    pub pa: f64,
    /// Connectivity accuracy; `None` without contact pairs involving a missing part.
    pub ca: Option<f64>,
}

/// The outcome of scoring one sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// Metrics.
    pub metrics: SampleMetrics,
    /// Selected toolkit indices, best score first.
    pub selected: Vec<usize>,
    /// For each missing part (in `sample.missing` order), the index into `selected` it is
    /// paired with.
    pub pairing: Vec<usize>,
}

/// The `k` highest-scoring toolkit indices (ties to the lower index), best first.
pub fn select_top_k(scores: &[f32], k: usize) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..scores.len()).collect();
    idx.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    idx.truncate(k);
    idx
}

/// Which selected candidates cover a missing part: `missing` holds the missing parts'
/// geometric classes, `selected` each selected candidate's class (`None` for a part of another
/// shape, which never counts). A multiset cover: two selected legs can cover two missing legs,
/// not three.
pub fn cover(missing: &[i64], selected: &[Option<i64>]) -> Vec<bool> {
    let mut need: HashMap<i64, usize> = HashMap::new();
    for &m in missing {
        *need.entry(m).or_default() += 1;
    }
    selected
        .iter()
        .map(|c| match c.and_then(|class| need.get_mut(&class)) {
            Some(n) if *n > 0 => {
                *n -= 1;
                true
            }
            _ => false,
        })
        .collect()
}

/// CA: the share of the contact pairs that involve a missing part whose two contact points
/// meet (within [`CONTACT_THRESHOLD`]) when each part is at its pose — a missing part at the
/// predicted pose of the candidate paired with it, a given part at its ground truth. `None`
/// when no such pair exists.
fn connectivity_accuracy(
    shape: &PreparedShape,
    sample: &Sample,
    poses: &[Pose],
    selected: &[usize],
    pairing: &[usize],
) -> Option<f64> {
    let missing_slot: HashMap<usize, usize> = sample
        .missing
        .iter()
        .enumerate()
        .map(|(i, &m)| (m, i))
        .collect();
    let pose_of = |part: usize| -> Pose {
        match missing_slot.get(&part) {
            Some(&i) => poses[selected[pairing[i]]],
            None => shape.part_poses[part],
        }
    };
    let p = shape.num_parts();
    let (mut pairs, mut good) = (0usize, 0usize);
    for i in 0..p {
        for j in i + 1..p {
            if !(missing_slot.contains_key(&i) || missing_slot.contains_key(&j)) {
                continue;
            }
            let (cij, cji) = (shape.contact(i, j), shape.contact(j, i));
            if cij[0] < 0.5 {
                continue;
            }
            pairs += 1;
            let a = pose_of(i).apply(&[[cij[1], cij[2], cij[3]]])[0];
            let b = pose_of(j).apply(&[[cji[1], cji[2], cji[3]]])[0];
            if dist2(&a, &b) < CONTACT_THRESHOLD {
                good += 1;
            }
        }
    }
    (pairs > 0).then(|| good as f64 / pairs as f64)
}

/// The posed parts of a shape, each in its own k-d tree: what [`score_sample_indexed`] needs
/// of the sample's assembly, built once for all of its samples.
pub fn posed_parts_index(shape: &PreparedShape) -> PartsIndex {
    PartsIndex::new((0..shape.num_parts()).map(|i| shape.posed_part(i)))
}

/// Scores one sample. `poses[j]` is the predicted pose of toolkit candidate `j` (only the
/// selected ones are used).
pub fn score_sample(
    shapes: &[PreparedShape],
    sample: &Sample,
    scores: &[f32],
    poses: &[Pose],
) -> Scored {
    let parts = posed_parts_index(&shapes[sample.shape]);
    score_sample_indexed(shapes, &parts, sample, scores, poses)
}

/// [`score_sample`] with the posed parts of the sample's assembly already indexed
/// ([`posed_parts_index`]).
pub fn score_sample_indexed(
    shapes: &[PreparedShape],
    parts: &PartsIndex,
    sample: &Sample,
    scores: &[f32],
    poses: &[Pose],
) -> Scored {
    let shape = &shapes[sample.shape];
    let k = sample.missing.len();
    let selected = select_top_k(scores, k);

    // MA: multiset cover by geometric class, same shape only.
    let missing: Vec<i64> = sample
        .missing
        .iter()
        .map(|&m| shape.geo_part_ids[m])
        .collect();
    let chosen: Vec<Option<i64>> = selected
        .iter()
        .map(|&j| sample.toolkit[j])
        .map(|c| (c.shape == sample.shape).then(|| shape.geo_part_ids[c.part]))
        .collect();
    let covered = cover(&missing, &chosen).into_iter().filter(|&c| c).count();
    let ma = covered as f64 / k.max(1) as f64;

    // Posed clouds.
    let placed: Vec<Vec<fit_data::Point>> = selected
        .iter()
        .map(|&j| {
            let c = sample.toolkit[j];
            poses[j].apply(&shapes[c.shape].part_pcs[c.part])
        })
        .collect();
    let truth: Vec<&[fit_data::Point]> = sample.missing.iter().map(|&m| parts.cloud(m)).collect();

    // Per (missing part i, selected candidate j): each point's squared distance to the nearest
    // point of the other cloud, both ways. Every Chamfer below is built from these (the
    // nearest point of a union is the nearest of its parts' nearest), so the clouds are
    // compared once; the values equal the k-d tree's bit for bit (`nearest_both`).
    let near: Vec<Vec<(Vec<f32>, Vec<f32>)>> = truth
        .iter()
        .map(|t| placed.iter().map(|p| nearest_both(t, p)).collect())
        .collect();

    // Pairing by Hungarian on Chamfer of the posed clouds.
    let cost: Vec<Vec<f64>> = near
        .iter()
        .map(|row| {
            row.iter()
                .map(|(t_to_p, p_to_t)| mean_nearest(t_to_p) + mean_nearest(p_to_t))
                .collect()
        })
        .collect();
    let pairing = fit_data::assignment::hungarian_min(&cost);
    let pa = pairing
        .iter()
        .enumerate()
        .filter(|&(i, &j)| cost[i][j] < PART_THRESHOLD)
        .count() as f64
        / k.max(1) as f64;

    // Each added point's distance to the true missing parts, and each true point's to the
    // added parts (in the order of the flattened clouds below).
    let placed_near: Vec<f32> = (0..placed.len())
        .flat_map(|j| {
            let n = placed[j].len();
            let near = &near;
            (0..n).map(move |q| {
                near.iter()
                    .map(|row| row[j].1[q])
                    .fold(f32::INFINITY, f32::min)
            })
        })
        .collect();
    let truth_near: Vec<f32> = (0..truth.len())
        .flat_map(|i| {
            let row = &near[i];
            (0..truth[i].len()).map(move |q| {
                row.iter()
                    .map(|(t_to_p, _)| t_to_p[q])
                    .fold(f32::INFINITY, f32::min)
            })
        })
        .collect();

    // SCD: the given parts are common to the completed and the true shape.
    let given: Vec<usize> = sample.given(shape.num_parts());
    let given_len = given.iter().map(|&g| parts.cloud(g).len()).sum();
    let placed_points: Vec<fit_data::Point> = placed.iter().flatten().copied().collect();
    let truth_points: Vec<fit_data::Point> = truth.iter().flat_map(|t| t.iter()).copied().collect();
    let (scd, scd_l1) = chamfers_with_shared_near(
        given_len,
        |p, own| parts.nearest_among(p, &given, own),
        &placed_points,
        &placed_near,
        &truth_points,
        &truth_near,
    );
    let scd_added = mean_nearest(&placed_near) + mean_nearest(&truth_near);

    let ca = connectivity_accuracy(shape, sample, poses, &selected, &pairing);
    Scored {
        metrics: SampleMetrics {
            ma,
            scd,
            scd_l1,
            scd_added,
            pa,
            ca,
        },
        selected,
        pairing,
    }
}

/// Means over samples (each sample counts once; CA over the samples that have it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Samples.
    pub samples: usize,
    /// Mean MA.
    #[serde(deserialize_with = "nan_if_null")]
    pub ma: f64,
    /// Mean SCD.
    #[serde(deserialize_with = "nan_if_null")]
    pub scd: f64,
    /// Mean SCD of unsquared distances (absent from tables written before it: NaN).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub scd_l1: f64,
    /// Mean SCD of the added parts.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub scd_added: f64,
    /// Mean PA.
    #[serde(deserialize_with = "nan_if_null")]
    pub pa: f64,
    /// Mean CA over samples with contact pairs (NaN when none has).
    #[serde(deserialize_with = "nan_if_null")]
    pub ca: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// JSON writes NaN as `null`; read it back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Averages per-sample metrics.
pub fn summarise<'a>(metrics: impl IntoIterator<Item = &'a SampleMetrics>) -> Summary {
    let (mut n, mut ma, mut scd, mut pa, mut ca, mut nca) = (0usize, 0.0, 0.0, 0.0, 0.0, 0usize);
    let (mut scd_added, mut scd_l1) = (0.0, 0.0);
    for m in metrics {
        n += 1;
        ma += m.ma;
        scd += m.scd;
        scd_l1 += m.scd_l1;
        scd_added += m.scd_added;
        pa += m.pa;
        if let Some(c) = m.ca {
            ca += c;
            nca += 1;
        }
    }
    let d = n.max(1) as f64;
    Summary {
        samples: n,
        ma: ma / d,
        scd: scd / d,
        scd_l1: scd_l1 / d,
        scd_added: scd_added / d,
        pa: pa / d,
        ca: if nca > 0 { ca / nca as f64 } else { f64::NAN },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use fit_data::toolkit::Candidate;

    /// Parts are single points at x = 0, 1, 2, … (canonical point at the origin, pose = the
    /// position); consecutive parts touch at their midpoint. `classes` are the geometric classes.
    fn line_shape(id: &str, classes: &[i64]) -> PreparedShape {
        let p = classes.len();
        let mut contacts = vec![0.0f32; p * p * 4];
        for i in 0..p.saturating_sub(1) {
            let j = i + 1;
            // Midpoint x = i + 0.5: in i's frame +0.5, in j's frame −0.5.
            contacts[(i * p + j) * 4..(i * p + j) * 4 + 4].copy_from_slice(&[1.0, 0.5, 0.0, 0.0]);
            contacts[(j * p + i) * 4..(j * p + i) * 4 + 4].copy_from_slice(&[1.0, -0.5, 0.0, 0.0]);
        }
        PreparedShape {
            id: id.into(),
            part_pcs: vec![vec![[0.0, 0.0, 0.0]]; p],
            part_poses: (0..p)
                .map(|i| Pose {
                    t: [i as f32, 0.0, 0.0],
                    ..Pose::IDENTITY
                })
                .collect(),
            part_ids: classes.to_vec(),
            geo_part_ids: classes.to_vec(),
            contact_points: contacts,
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    fn at(x: f32) -> Pose {
        Pose {
            t: [x, 0.0, 0.0],
            ..Pose::IDENTITY
        }
    }

    /// SCD through the per-part trees equals SCD with one k-d tree over each sample's given
    /// points (the form it replaced) bit for bit, on 11-part assemblies of 64 points a part
    /// with the candidates placed near, but not at, their true poses.
    #[test]
    fn scd_by_part_trees_equals_one_tree_over_the_given_points() {
        use fit_data::chamfer::chamfer_with_shared;
        use fit_data::nn::NearestIndex;
        use fit_data::toolkit::{ToolkitKind, eval_samples};
        let shapes = crate::bench::shapes(3, 64, 5);
        for k in [1, 2] {
            let samples = eval_samples(&shapes, k, ToolkitKind::Original, 0);
            assert!(samples.len() > 10);
            for (n, s) in samples.iter().enumerate() {
                let shape = &shapes[s.shape];
                let poses: Vec<Pose> = s
                    .toolkit
                    .iter()
                    .map(|c| {
                        let mut p = shapes[c.shape].part_poses[c.part];
                        p.t[0] += 0.01 * (1 + n % 7) as f32;
                        p
                    })
                    .collect();
                let scores: Vec<f32> = s.toolkit.iter().map(|c| c.correct as u8 as f32).collect();
                let r = score_sample(&shapes, s, &scores, &poses);
                let given: Vec<fit_data::Point> = s
                    .given(shape.num_parts())
                    .iter()
                    .flat_map(|&g| shape.posed_part(g))
                    .collect();
                let placed: Vec<fit_data::Point> = r
                    .selected
                    .iter()
                    .flat_map(|&j| {
                        let c = s.toolkit[j];
                        poses[j].apply(&shapes[c.shape].part_pcs[c.part])
                    })
                    .collect();
                let truth: Vec<fit_data::Point> = s
                    .missing
                    .iter()
                    .flat_map(|&m| shape.posed_part(m))
                    .collect();
                let want = chamfer_with_shared(&NearestIndex::new(&given), &placed, &truth);
                assert!(want > 0.0);
                assert_eq!(
                    r.metrics.scd.to_bits(),
                    want.to_bits(),
                    "k = {k}, sample {n}"
                );
            }
        }
    }

    #[test]
    fn perfect_prediction_scores_one_and_zero_scd() {
        let shapes = vec![line_shape("a", &[0, 1, 2])];
        let sample = Sample {
            shape: 0,
            missing: vec![1],
            toolkit: vec![
                Candidate {
                    shape: 0,
                    part: 0,
                    correct: false,
                },
                Candidate {
                    shape: 0,
                    part: 1,
                    correct: true,
                },
            ],
        };
        let r = score_sample(&shapes, &sample, &[0.1, 0.9], &[at(5.0), at(1.0)]);
        assert_eq!(r.selected, vec![1]);
        assert_eq!(
            r.metrics,
            SampleMetrics {
                ma: 1.0,
                scd: 0.0,
                scd_l1: 0.0,
                scd_added: 0.0,
                pa: 1.0,
                ca: Some(1.0)
            }
        );
    }

    #[test]
    fn known_pose_errors_give_known_values() {
        let shapes = vec![line_shape("a", &[0, 1])];
        let sample = Sample {
            shape: 0,
            missing: vec![1],
            toolkit: vec![Candidate {
                shape: 0,
                part: 1,
                correct: true,
            }],
        };
        // Off by 0.2: part Chamfer 0.04 + 0.04 = 0.08 > 0.01 → PA 0; contact distance² 0.04 → CA 0;
        // SCD: {0, 1.2} vs {0, 1}: (0 + 0.04) / 2 each way → 0.04.
        let r = score_sample(&shapes, &sample, &[1.0], &[at(1.2)]);
        assert_eq!(r.metrics.ma, 1.0);
        assert_eq!(r.metrics.pa, 0.0);
        assert_eq!(r.metrics.ca, Some(0.0));
        assert!((r.metrics.scd - 0.04).abs() < 1e-6, "{}", r.metrics.scd);
        // Unsquared: (0 + 0.2) / 2 each way → 0.2 (five times the squared SCD here).
        assert!(
            (r.metrics.scd_l1 - 0.2).abs() < 1e-6,
            "{}",
            r.metrics.scd_l1
        );
        // The added part alone: {1.2} vs {1}: 0.04 each way → 0.08, undiluted by the given part.
        assert!(
            (r.metrics.scd_added - 0.08).abs() < 1e-6,
            "{}",
            r.metrics.scd_added
        );
        // Off by 0.05: part Chamfer 0.005 < 0.01 → PA 1; contact distance² 0.0025 → CA 1.
        let r = score_sample(&shapes, &sample, &[1.0], &[at(1.05)]);
        assert_eq!((r.metrics.pa, r.metrics.ca), (1.0, Some(1.0)));
        assert!((r.metrics.scd - 0.0025).abs() < 1e-6);
        assert!((r.metrics.scd_l1 - 0.05).abs() < 1e-6);
    }

    #[test]
    fn chamfers_equal_the_double_loop_over_the_whole_clouds() {
        use fit_data::chamfer::chamfer_dense;
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut shape = line_shape("a", &[0, 1, 2, 3, 4]);
        // 5 parts of 37 random points each (not a multiple of the SIMD lanes), spread out.
        shape.part_pcs = (0..5)
            .map(|_| {
                (0..37)
                    .map(|_| [rng.random::<f32>() * 0.3, rng.random(), rng.random()])
                    .collect()
            })
            .collect();
        let sample = Sample {
            shape: 0,
            missing: vec![1, 3],
            toolkit: [1, 3, 4]
                .map(|part| Candidate {
                    shape: 0,
                    part,
                    correct: true,
                })
                .to_vec(),
        };
        // Candidates 1 and 3 selected, each placed near (not at) one of the missing parts, the
        // pairing crossed: candidate 1 lands on part 3's place and candidate 3 on part 1's.
        let poses = [at(3.05), at(1.02), at(7.0)];
        let r = score_sample(&[shape.clone()], &sample, &[0.9, 0.8, 0.1], &poses);
        let placed: Vec<Vec<fit_data::Point>> = [0, 1]
            .map(|j| poses[j].apply(&shape.part_pcs[[1, 3][j]]))
            .to_vec();
        let truth: Vec<Vec<fit_data::Point>> = [1, 3].map(|m| shape.posed_part(m)).to_vec();
        let given: Vec<fit_data::Point> = [0, 2, 4]
            .iter()
            .flat_map(|&g| shape.posed_part(g))
            .collect();
        let cat = |x: &[Vec<fit_data::Point>]| x.concat();
        let with_given = |x: &[Vec<fit_data::Point>]| [given.clone(), cat(x)].concat();
        let scd = chamfer_dense(&with_given(&placed), &with_given(&truth));
        let added = chamfer_dense(&cat(&placed), &cat(&truth));
        assert!(
            (r.metrics.scd - scd).abs() < 1e-9,
            "{} vs {scd}",
            r.metrics.scd
        );
        assert!((r.metrics.scd_added - added).abs() < 1e-9);
        // The unsquared SCD by the double loop.
        let l1 = |x: &[fit_data::Point], y: &[fit_data::Point]| -> f64 {
            x.iter()
                .map(|p| {
                    y.iter()
                        .map(|q| (dist2(p, q) as f64).sqrt())
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / x.len() as f64
        };
        let (c, t) = (with_given(&placed), with_given(&truth));
        let scd_l1 = l1(&c, &t) + l1(&t, &c);
        assert!(
            (r.metrics.scd_l1 - scd_l1).abs() < 1e-6,
            "{} vs {scd_l1}",
            r.metrics.scd_l1
        );
        // Pairing: of the two assignments, the one of lower total Chamfer.
        let c = |i: usize, j: usize| chamfer_dense(&truth[i], &placed[j]);
        let crossed = c(0, 1) + c(1, 0) < c(0, 0) + c(1, 1);
        assert!(crossed);
        assert_eq!(r.pairing, vec![1, 0]);
        let pa = [c(0, 1), c(1, 0)]
            .iter()
            .filter(|&&d| d < PART_THRESHOLD)
            .count();
        assert_eq!(r.metrics.pa, pa as f64 / 2.0);
    }

    #[test]
    fn match_accuracy_counts_a_multiset_and_never_other_shapes() {
        // Shape 0: legs (class 0) at parts 0, 1, 2; seat (class 1) at part 3. Shape 1: a copy.
        let shapes = vec![
            line_shape("a", &[0, 0, 0, 1]),
            line_shape("b", &[0, 0, 0, 1]),
        ];
        let c = |shape, part| Candidate {
            shape,
            part,
            correct: false,
        };
        let poses = vec![Pose::IDENTITY; 4];
        // Two legs missing, two legs of the same shape selected: MA = 1.
        let s = Sample {
            shape: 0,
            missing: vec![0, 1],
            toolkit: vec![c(0, 2), c(0, 0), c(0, 3), c(1, 1)],
        };
        assert_eq!(
            score_sample(&shapes, &s, &[0.9, 0.8, 0.1, 0.2], &poses)
                .metrics
                .ma,
            1.0
        );
        // A leg and the seat missing, two legs selected: only one is covered: MA = 0.5.
        let s = Sample {
            shape: 0,
            missing: vec![0, 3],
            toolkit: vec![c(0, 2), c(0, 0), c(0, 3), c(1, 3)],
        };
        assert_eq!(
            score_sample(&shapes, &s, &[0.9, 0.8, 0.1, 0.2], &poses)
                .metrics
                .ma,
            0.5
        );
        // The seat of another shape is never correct: MA = 0.5 (the leg only).
        assert_eq!(
            score_sample(&shapes, &s, &[0.9, 0.1, 0.2, 0.8], &poses)
                .metrics
                .ma,
            0.5
        );
    }

    #[test]
    fn samples_without_contacts_have_no_ca_and_are_left_out_of_its_mean() {
        let mut shape = line_shape("a", &[0, 1]);
        shape.contact_points.iter_mut().for_each(|x| *x = 0.0);
        let shapes = vec![shape];
        let sample = Sample {
            shape: 0,
            missing: vec![1],
            toolkit: vec![Candidate {
                shape: 0,
                part: 1,
                correct: true,
            }],
        };
        let r = score_sample(&shapes, &sample, &[1.0], &[at(1.0)]);
        assert_eq!(r.metrics.ca, None);
        let with = SampleMetrics {
            ma: 0.0,
            scd: 1.0,
            scd_l1: 2.0,
            scd_added: 2.0,
            pa: 0.0,
            ca: Some(0.5),
        };
        let s = summarise([&r.metrics, &with]);
        assert_eq!((s.samples, s.ma, s.pa, s.ca), (2, 0.5, 0.5, 0.5));
        assert!((s.scd - 0.5).abs() < 1e-12);
        assert!((s.scd_added - (r.metrics.scd_added + 2.0) / 2.0).abs() < 1e-12);
        assert_eq!(select_top_k(&[0.5, 0.9, 0.5], 2), vec![1, 0]);
    }
}
