//! Pictures of evaluated samples (`fit-eval --render N`): the prediction (given parts grey at
//! their ground-truth poses, chosen candidates at their predicted poses, green when correct and
//! red when not) beside the ground truth (given parts grey, missing parts blue).

use std::collections::HashMap;

use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_render::{Item, Rgb, RgbImage, Scene};

use crate::eval::SampleRecord;

const GREY: Rgb<u8> = Rgb([165, 165, 165]);
const GREEN: Rgb<u8> = Rgb([40, 170, 70]);
const RED: Rgb<u8> = Rgb([215, 40, 40]);
const BLUE: Rgb<u8> = Rgb([40, 100, 215]);

/// Whether each selected candidate is correct, counting a multiset: every missing part can be
/// covered once, by a candidate of its own shape and geometric class.
pub(crate) fn selected_correct(
    shapes: &HashMap<&str, &PreparedShape>,
    r: &SampleRecord,
) -> Vec<bool> {
    let Some(own) = shapes.get(r.shape.as_str()) else {
        return vec![false; r.selected.len()];
    };
    let missing: Vec<i64> = r.missing.iter().map(|&m| own.geo_part_ids[m]).collect();
    let chosen: Vec<Option<i64>> = r
        .selected
        .iter()
        .map(|&j| &r.toolkit[j])
        .map(|c| (c.shape == r.shape).then(|| own.geo_part_ids[c.part]))
        .collect();
    crate::eval::metrics::cover(&missing, &chosen)
}

fn cloud(points: &[[f32; 3]], pose: &Pose, colour: Rgb<u8>) -> Item {
    Item::Points {
        points: pose.apply(points),
        colour,
    }
}

/// The prediction of one evaluated sample (given parts grey at their true poses, the picks at
/// their predicted poses, green when right, red when not) and the ground truth (missing parts
/// blue), each rendered at `size`; `None` if its shapes are not in `shapes`.
fn prediction_and_truth(
    shapes: &HashMap<&str, &PreparedShape>,
    r: &SampleRecord,
    size: u32,
) -> Option<(RgbImage, RgbImage)> {
    let own = shapes.get(r.shape.as_str())?;
    let given: Vec<usize> = (0..own.num_parts())
        .filter(|i| !r.missing.contains(i))
        .collect();
    let mut predicted = Scene::new();
    let mut truth = Scene::new();
    for &g in &given {
        predicted.push(cloud(&own.part_pcs[g], &own.part_poses[g], GREY));
        truth.push(cloud(&own.part_pcs[g], &own.part_poses[g], GREY));
    }
    for &m in &r.missing {
        truth.push(cloud(&own.part_pcs[m], &own.part_poses[m], BLUE));
    }
    let correct = selected_correct(shapes, r);
    for ((&j, pose), ok) in r.selected.iter().zip(&r.poses).zip(&correct) {
        let c = &r.toolkit[j];
        let src = shapes.get(c.shape.as_str())?;
        predicted.push(cloud(
            &src.part_pcs[c.part],
            &Pose::from_array(pose),
            if *ok { GREEN } else { RED },
        ));
    }
    Some((predicted.render(size, size), truth.render(size, size)))
}

/// The two-tile picture of one evaluated sample; `None` if its shapes are not in `shapes`.
pub fn render_sample(
    shapes: &HashMap<&str, &PreparedShape>,
    r: &SampleRecord,
    size: u32,
) -> Option<RgbImage> {
    let (predicted, truth) = prediction_and_truth(shapes, r, size)?;
    let m = &r.metrics;
    let caption = format!(
        "{} k={} {}: MA {:.2} PA {:.2}",
        r.shape, r.k, r.toolkit_kind, m.ma, m.pa
    );
    Some(fit_render::sheet::sheet(
        &[(predicted, caption), (truth, "ground truth".into())],
        2,
    ))
}

/// Whether two evaluations' records are of the same samples, in the same order (the same
/// assembly, missing parts and toolkit at every index).
pub fn same_samples(a: &[SampleRecord], b: &[SampleRecord]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(x, y)| {
            x.shape == y.shape
                && x.k == y.k
                && x.toolkit_kind == y.toolkit_kind
                && x.missing == y.missing
                && x.toolkit == y.toolkit
        })
}

/// The paper's Fig. 2 (c) pick, from the full model's records and each ablation's on the same
/// samples ([`same_samples`]): among the k = 1 samples of the first toolkit kind met, those the
/// full model picks and places right (MA = PA = 1) while every ablation picks right and places
/// wrong (MA = 1, PA = 0) — what the component adds is the pose —, the one of median "SCD
/// added" summed over the ablations (the lower of two middle ones; ties to the earlier
/// sample). `None` when no sample qualifies.
pub fn figure2c_pick(full: &[SampleRecord], ablations: &[&[SampleRecord]]) -> Option<usize> {
    let kind = full.iter().find(|r| r.k == 1)?.toolkit_kind;
    let added = |i: usize| -> f64 { ablations.iter().map(|a| a[i].metrics.scd_added).sum() };
    let mut qualify: Vec<usize> = (0..full.len())
        .filter(|&i| {
            let r = &full[i];
            r.k == 1
                && r.toolkit_kind == kind
                && r.metrics.ma == 1.0
                && r.metrics.pa == 1.0
                && ablations.iter().all(|a| {
                    a.get(i)
                        .is_some_and(|x| x.metrics.ma == 1.0 && x.metrics.pa == 0.0)
                })
        })
        .collect();
    // Stable: equal sums keep the earlier sample first.
    qualify.sort_by(|&a, &b| added(a).total_cmp(&added(b)));
    (!qualify.is_empty()).then(|| qualify[(qualify.len() - 1) / 2])
}

/// Fig. 2 (c) as one picture: sample `i` completed by the full model and by each ablation
/// (`(name, records)`), beside the ground truth; `None` if its shapes are not in `shapes`.
pub fn figure2c(
    shapes: &HashMap<&str, &PreparedShape>,
    full: &[SampleRecord],
    ablations: &[(String, &[SampleRecord])],
    i: usize,
    size: u32,
) -> Option<RgbImage> {
    let caption = |name: &str, r: &SampleRecord| {
        format!(
            "{name}: PA {:.0}, SCD added {:.4}",
            r.metrics.pa, r.metrics.scd_added
        )
    };
    let (predicted, truth) = prediction_and_truth(shapes, &full[i], size)?;
    let mut tiles = vec![(predicted, caption("FiT", &full[i]))];
    for (name, records) in ablations {
        let (p, _) = prediction_and_truth(shapes, &records[i], size)?;
        tiles.push((p, caption(name, &records[i])));
    }
    tiles.push((truth, format!("ground truth ({})", full[i].shape)));
    let columns = tiles.len();
    Some(fit_render::sheet::sheet(&tiles, columns))
}

/// The paper's Fig. 2, panels (a) and (b), picked by a fixed rule from evaluated k = 1
/// samples, per toolkit kind (in the order first met): (a) a completion, the sample of median
/// "SCD added" among those picked and placed right (MA = 1, PA = 1; the lower of the two
/// middle ones); (b) a plausible wrong one, the sample of lowest "SCD added" among those picked
/// wrong (MA = 0). Returns the indices into `records`, `(kind, a, b)`, `None` where a group is
/// empty. Panel (c) is [`figure2c_pick`].
pub fn figure2_picks(
    records: &[SampleRecord],
) -> Vec<(&'static str, Option<usize>, Option<usize>)> {
    let mut kinds: Vec<&'static str> = Vec::new();
    for r in records.iter().filter(|r| r.k == 1) {
        if !kinds.contains(&r.toolkit_kind) {
            kinds.push(r.toolkit_kind);
        }
    }
    let added = |i: &usize| records[*i].metrics.scd_added;
    kinds
        .into_iter()
        .map(|kind| {
            let of_kind = || {
                (0..records.len())
                    .filter(move |&i| records[i].k == 1 && records[i].toolkit_kind == kind)
            };
            let mut right: Vec<usize> = of_kind()
                .filter(|&i| records[i].metrics.ma == 1.0 && records[i].metrics.pa == 1.0)
                .collect();
            // Stable, and `min_by` keeps the first minimum: ties go to the earlier sample.
            right.sort_by(|a, b| added(a).total_cmp(&added(b)));
            let a = (!right.is_empty()).then(|| right[(right.len() - 1) / 2]);
            let b = of_kind()
                .filter(|&i| records[i].metrics.ma == 0.0)
                .min_by(|a, b| added(a).total_cmp(&added(b)));
            (kind, a, b)
        })
        .collect()
}

/// Fig. 2 (a) and (b) as one picture: a row per toolkit kind, the completion beside the
/// plausible wrong one (each as [`render_sample`] draws it), with the picks' descriptions.
pub fn figure2(
    shapes: &HashMap<&str, &PreparedShape>,
    records: &[SampleRecord],
    size: u32,
) -> (RgbImage, Vec<String>) {
    let mut tiles = Vec::new();
    let mut picked = Vec::new();
    let blank = || {
        RgbImage::from_pixel(
            2 * size,
            size + fit_render::sheet::CAPTION,
            Rgb([255, 255, 255]),
        )
    };
    for (kind, a, b) in figure2_picks(records) {
        for (panel, pick) in [("(a) completion", a), ("(b) plausible, wrong", b)] {
            let img = pick.and_then(|i| render_sample(shapes, &records[i], size));
            let label = match pick {
                Some(i) => format!(
                    "{panel}, {kind}: {} (SCD added {:.4})",
                    records[i].shape, records[i].metrics.scd_added
                ),
                None => format!("{panel}, {kind}: no such sample"),
            };
            tiles.push((img.unwrap_or_else(blank), label.clone()));
            picked.push(label);
        }
    }
    (fit_render::sheet::sheet(&tiles, 2), picked)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::CandidateRecord;
    use crate::eval::metrics::SampleMetrics;

    fn shape(id: &str, classes: &[i64]) -> PreparedShape {
        let n = classes.len();
        PreparedShape {
            id: id.into(),
            part_pcs: (0..n)
                .map(|i| vec![[i as f32 * 0.1, 0.0, 0.0], [i as f32 * 0.1, 0.1, 0.0]])
                .collect(),
            part_poses: vec![Pose::IDENTITY; n],
            part_ids: classes.to_vec(),
            geo_part_ids: classes.to_vec(),
            contact_points: vec![0.0; n * n * 4],
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    /// A k = 1 sample of `shape` with these metrics and nothing else.
    fn record(shape: &str, kind: &'static str, ma: f64, pa: f64, added: f64) -> SampleRecord {
        SampleRecord {
            shape: shape.into(),
            k: 1,
            toolkit_kind: kind,
            missing: vec![0],
            toolkit: Vec::new(),
            scores: Vec::new(),
            selected: Vec::new(),
            poses: Vec::new(),
            slots: None,
            identical: false,
            metrics: SampleMetrics {
                ma,
                scd: 0.0,
                scd_l1: 0.0,
                scd_added: added,
                pa,
                ca: None,
            },
        }
    }

    #[test]
    fn figure2_picks_the_median_right_sample_and_the_nearest_wrong_one() {
        let rec = |kind, ma, pa, added| record("a", kind, ma, pa, added);
        let records = vec![
            rec("original", 1.0, 1.0, 0.004), // 0
            rec("original", 1.0, 0.0, 0.001), // 1: right part, wrong place: neither panel
            rec("original", 1.0, 1.0, 0.002), // 2
            rec("original", 0.0, 0.0, 0.09),  // 3
            rec("original", 1.0, 1.0, 0.003), // 4: the median of 0.002, 0.003, 0.004
            rec("original", 0.0, 0.0, 0.05),  // 5: the nearest wrong one
            rec("blended", 1.0, 1.0, 0.01),   // 6
            rec("blended", 1.0, 1.0, 0.02),   // 7: (a) the lower of the two middle ones is 6
        ];
        assert_eq!(
            figure2_picks(&records),
            vec![("original", Some(4), Some(5)), ("blended", Some(6), None)]
        );
    }

    #[test]
    fn figure2c_picks_the_median_sample_every_ablation_places_wrong() {
        let full = vec![
            record("s0", "original", 1.0, 1.0, 0.0),
            record("s1", "original", 1.0, 1.0, 0.0),
            record("s2", "original", 1.0, 0.0, 0.0), // the full model places it wrong
            record("s3", "original", 1.0, 1.0, 0.0),
            record("s4", "original", 1.0, 1.0, 0.0),
            record("s5", "blended", 1.0, 1.0, 0.0), // another toolkit
        ];
        let a = vec![
            record("s0", "original", 1.0, 0.0, 0.03),
            record("s1", "original", 1.0, 0.0, 0.01),
            record("s2", "original", 1.0, 0.0, 0.02),
            record("s3", "original", 0.0, 0.0, 0.02), // a wrong pick: not the pose's doing
            record("s4", "original", 1.0, 0.0, 0.05),
            record("s5", "blended", 1.0, 0.0, 0.02),
        ];
        let mut b = a.clone();
        b[4].metrics.pa = 1.0; // the second ablation places s4 right
        // With `a` alone s1 (0.01), s0 (0.03) and s4 (0.05) qualify: the median is s0.
        assert_eq!(figure2c_pick(&full, &[&a]), Some(0));
        // With both: s1 (0.02), s0 (0.06) → the lower middle one, s1.
        assert_eq!(figure2c_pick(&full, &[&a, &b]), Some(1));
        assert!(same_samples(&full, &a));
        let mut other = a.clone();
        other[1].missing = vec![1];
        assert!(!same_samples(&full, &other));
        assert!(!same_samples(&full, &a[..5]));
        assert_eq!(figure2c_pick(&full[2..3], &[&a[2..3]]), None);
    }

    #[test]
    fn correctness_is_a_multiset_over_own_shape_and_class() {
        let a = shape("a", &[0, 1, 1, 2]);
        // Shape b's parts lie elsewhere, so its (wrong) part is not hidden behind a's.
        let mut b = shape("b", &[0, 1, 1, 2]);
        b.part_pcs.iter_mut().flatten().for_each(|p| p[1] += 0.5);
        let shapes: HashMap<&str, &PreparedShape> = [("a", &a), ("b", &b)].into_iter().collect();
        let cand = |s: &str, p: usize| CandidateRecord {
            shape: s.into(),
            part: p,
        };
        let r = SampleRecord {
            shape: "a".into(),
            k: 2,
            toolkit_kind: "original",
            missing: vec![1, 3],
            // Two legs of class 1 for one missing class-1 part, and a class-1 part of "b".
            toolkit: vec![cand("a", 1), cand("a", 2), cand("b", 1), cand("a", 3)],
            scores: vec![0.9, 0.8, 0.7, 0.1],
            selected: vec![0, 1, 2],
            poses: vec![Pose::IDENTITY.to_array(); 3],
            slots: None,
            identical: false,
            metrics: SampleMetrics {
                ma: 0.5,
                scd: 0.0,
                scd_l1: 0.0,
                scd_added: 0.0,
                pa: 0.0,
                ca: None,
            },
        };
        assert_eq!(selected_correct(&shapes, &r), vec![true, false, false]);
        let img = render_sample(&shapes, &r, 64).unwrap();
        let [greenish, reddish] = [(1, 0), (0, 1)].map(|(hi, lo)| {
            img.pixels()
                .filter(|p| i32::from(p.0[hi]) > i32::from(p.0[lo]) + 50 && p.0[2] < 120)
                .count()
        });
        assert!(greenish > 0, "a correct part is drawn green");
        assert!(reddish > 0, "a wrong part is drawn red");
    }
}
