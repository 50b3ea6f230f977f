//! `fit-data stats`: what a prepared folder holds.

use std::collections::BTreeMap;
use std::fmt::Write;

use crate::partnet::Split;
use crate::prepared::Dataset;

/// Summary statistics of one prepared split.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitStats {
    /// The split.
    pub split: Split,
    /// Number of shapes.
    pub shapes: usize,
    /// Number of shapes per part count.
    pub parts_histogram: BTreeMap<usize, usize>,
    /// Number of parts per semantic class label.
    pub class_counts: BTreeMap<String, usize>,
    /// Share of shapes with at least two geometrically identical parts.
    pub share_with_identical_parts: f64,
    /// Mean number of contact pairs per shape.
    pub mean_contact_pairs: f64,
    /// Symmetry residuals: min, median, max.
    pub sym_residual: [f64; 3],
    /// Skips by reason.
    pub skip_counts: BTreeMap<String, usize>,
}

/// Computes the statistics of a loaded split.
pub fn split_stats(data: &Dataset) -> SplitStats {
    let m = &data.manifest;
    let mut parts_histogram = BTreeMap::new();
    let mut class_counts = BTreeMap::new();
    let mut with_identical = 0usize;
    let mut contact_pairs = 0usize;
    for s in &data.shapes {
        *parts_histogram.entry(s.num_parts()).or_default() += 1;
        for &c in &s.part_ids {
            let label = usize::try_from(c)
                .ok()
                .and_then(|c| m.classes.get(c))
                .cloned()
                .unwrap_or_else(|| format!("#{c}"));
            *class_counts.entry(label).or_default() += 1;
        }
        let mut geo = s.geo_part_ids.clone();
        geo.sort_unstable();
        if geo.windows(2).any(|w| w[0] == w[1]) {
            with_identical += 1;
        }
        let p = s.num_parts();
        contact_pairs += (0..p)
            .flat_map(|i| (i + 1..p).map(move |j| (i, j)))
            .filter(|&(i, j)| s.contact(i, j)[0] > 0.5)
            .count();
    }
    let mut res: Vec<f64> = m.shapes.iter().map(|s| s.sym_residual).collect();
    res.sort_by(f64::total_cmp);
    let n = data.shapes.len().max(1) as f64;
    SplitStats {
        split: m.split,
        shapes: data.shapes.len(),
        parts_histogram,
        class_counts,
        share_with_identical_parts: with_identical as f64 / n,
        mean_contact_pairs: contact_pairs as f64 / n,
        sym_residual: if res.is_empty() {
            [f64::NAN; 3]
        } else {
            [res[0], res[res.len() / 2], res[res.len() - 1]]
        },
        skip_counts: m.skip_counts.clone(),
    }
}

/// Renders the statistics as text.
pub fn render(stats: &SplitStats) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "== {} : {} shapes", stats.split.name(), stats.shapes);
    let _ = writeln!(s, "parts per shape:");
    let top = stats
        .parts_histogram
        .values()
        .copied()
        .max()
        .unwrap_or(1)
        .max(1);
    for (p, c) in &stats.parts_histogram {
        let _ = writeln!(
            s,
            "  {p:>3} parts {c:>6}  {}",
            "#".repeat((c * 40).div_ceil(top))
        );
    }
    let _ = writeln!(s, "parts per class:");
    for (label, c) in &stats.class_counts {
        let _ = writeln!(s, "  {c:>7}  {label}");
    }
    let _ = writeln!(
        s,
        "shapes with geometrically identical parts: {:.1}%",
        100.0 * stats.share_with_identical_parts
    );
    let _ = writeln!(
        s,
        "contact pairs per shape (mean): {:.2}",
        stats.mean_contact_pairs
    );
    let [lo, med, hi] = stats.sym_residual;
    let _ = writeln!(
        s,
        "symmetry residual (Chamfer): min {lo:.2e}  median {med:.2e}  max {hi:.2e}"
    );
    if stats.skip_counts.is_empty() {
        let _ = writeln!(s, "skipped: none");
    } else {
        let list: Vec<String> = stats
            .skip_counts
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(s, "skipped: {}", list.join(", "));
    }
    s
}

/// How much a prepared folder looks like real furniture: the statistics `fit-data stats
/// --compare` sets side by side for the generator and real models (`docs/data.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct Realism {
    /// Items (shapes) over all splits.
    pub items: usize,
    /// Parts per item: mean, median, min, max.
    pub parts: [f64; 4],
    /// Share of parts that have a geometrically identical sibling (the same `geo_part_ids`).
    pub identical_share: f64,
    /// Elongated parts (longest canonical extent at least [`ELONGATED`] × the second).
    pub elongated: usize,
    /// Of the elongated parts within 30° of vertical, the share leaning 3° or more.
    pub leaning_share: f64,
    /// Elongated parts leaning 3°–87° from vertical and from horizontal alike: neither upright
    /// nor lying (splayed legs, raked posts, angled arms and stretchers).
    pub oblique_share: f64,
    /// Median of the middle canonical extent over the longest, and of the shortest over the
    /// longest (a board: ≈ 1 and ≪ 1; a leg: both ≪ 1).
    pub aspect: [f64; 2],
    /// Median mirror-symmetry residual of the items (Chamfer between an item and its mirror
    /// image about its best plane, as preparation measures it; 0 = exact mirror image).
    pub asymmetry: f64,
}

/// Longest over second-longest canonical extent from which a part counts as elongated.
pub const ELONGATED: f32 = 3.0;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if !n.is_multiple_of(2) {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The angle in degrees between a part's long (first canonical) axis and the vertical y.
pub fn lean_from_vertical(pose: &crate::geometry::Pose) -> f64 {
    let axis = pose.rotation().column(0).into_owned();
    let cos = (axis.y.abs() / axis.norm().max(1e-12)).min(1.0);
    cos.acos().to_degrees()
}

/// [`Realism`] of the splits of one prepared folder, pooled.
pub fn realism(splits: &[Dataset]) -> Realism {
    let mut parts = Vec::new();
    let (mut with_twin, mut all_parts, mut elongated) = (0usize, 0usize, 0usize);
    let (mut upright, mut leaning, mut oblique) = (0usize, 0usize, 0usize);
    let (mut mid, mut short) = (Vec::new(), Vec::new());
    let mut asym = Vec::new();
    for data in splits {
        asym.extend(data.manifest.shapes.iter().map(|s| s.sym_residual));
        for s in &data.shapes {
            parts.push(s.num_parts() as f64);
            for (i, &g) in s.geo_part_ids.iter().enumerate() {
                all_parts += 1;
                if s.geo_part_ids.iter().filter(|&&h| h == g).count() > 1 {
                    with_twin += 1;
                }
                let e = crate::canonical::extents(&s.part_pcs[i]);
                let mut sorted = e;
                sorted.sort_by(|a, b| b.total_cmp(a));
                if sorted[0] > 0.0 {
                    mid.push((sorted[1] / sorted[0]) as f64);
                    short.push((sorted[2] / sorted[0]) as f64);
                }
                if sorted[0] >= ELONGATED * sorted[1] {
                    elongated += 1;
                    let lean = lean_from_vertical(&s.part_poses[i]);
                    if lean < 30.0 {
                        upright += 1;
                        if lean >= 3.0 {
                            leaning += 1;
                        }
                    }
                    if (3.0..87.0).contains(&lean) {
                        oblique += 1;
                    }
                }
            }
        }
    }
    let share = |a: usize, b: usize| {
        if b == 0 {
            f64::NAN
        } else {
            a as f64 / b as f64
        }
    };
    let n = parts.len();
    Realism {
        items: n,
        parts: [
            parts.iter().sum::<f64>() / n.max(1) as f64,
            median(parts.clone()),
            parts.iter().copied().fold(f64::INFINITY, f64::min),
            parts.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        identical_share: share(with_twin, all_parts),
        elongated,
        leaning_share: share(leaning, upright),
        oblique_share: share(oblique, elongated),
        aspect: [median(mid), median(short)],
        asymmetry: median(asym),
    }
}

/// The [`Realism`] of several folders side by side, one column each, as Markdown.
pub fn render_realism(columns: &[(String, Realism)]) -> String {
    let mut s = String::new();
    let names: Vec<&str> = columns.iter().map(|(n, _)| n.as_str()).collect();
    let _ = writeln!(s, "| statistic | {} |", names.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(columns.len()));
    let row = |s: &mut String, name: &str, f: &dyn Fn(&Realism) -> String| {
        let cells: Vec<String> = columns.iter().map(|(_, r)| f(r)).collect();
        let _ = writeln!(s, "| {name} | {} |", cells.join(" | "));
    };
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    row(&mut s, "items", &|r| r.items.to_string());
    row(&mut s, "parts per item: mean (median, range)", &|r| {
        format!(
            "{:.1} ({}, {}–{})",
            r.parts[0], r.parts[1], r.parts[2], r.parts[3]
        )
    });
    row(&mut s, "parts with an identical sibling", &|r| {
        pct(r.identical_share)
    });
    row(
        &mut s,
        "elongated parts (long ≥ 3 × middle extent)",
        &|r| r.elongated.to_string(),
    );
    row(
        &mut s,
        "near-vertical elongated parts leaning 3–30°",
        &|r| pct(r.leaning_share),
    );
    row(
        &mut s,
        "elongated parts oblique (3–87° from vertical)",
        &|r| pct(r.oblique_share),
    );
    row(&mut s, "median middle / longest extent", &|r| {
        format!("{:.2}", r.aspect[0])
    });
    row(&mut s, "median shortest / longest extent", &|r| {
        format!("{:.3}", r.aspect[1])
    });
    row(&mut s, "median mirror residual (Chamfer)", &|r| {
        format!("{:.2e}", r.asymmetry)
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    #[test]
    fn lean_from_vertical_by_hand() {
        // Long axis along y: 0°; turned 20° about z: 20°; lying along x: 90°.
        let upright = Matrix3::from_columns(&[Vector3::y(), -Vector3::x(), Vector3::z()]);
        assert!(lean_from_vertical(&Pose::from_rotation(&upright, Vector3::zeros())) < 1e-3);
        let tilted =
            Rotation3::from_axis_angle(&Vector3::z_axis(), 20f64.to_radians()).matrix() * upright;
        let lean = lean_from_vertical(&Pose::from_rotation(&tilted, Vector3::zeros()));
        assert!((lean - 20.0).abs() < 1e-3, "{lean}");
        let lying = Pose::from_rotation(&Matrix3::identity(), Vector3::zeros());
        assert!((lean_from_vertical(&lying) - 90.0).abs() < 1e-3);
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(vec![]).is_nan());
    }
}
