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
