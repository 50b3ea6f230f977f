//! The paper's tables from evaluated samples: Table 1 (rows k × toolkit; MA, SCD, PA, CA) and
//! Table 3 (k = 2 split into identical / non-identical pairs, with their proportion), as
//! Markdown, JSON and CSV. MA, PA and CA are in percent as in the paper.

use serde::{Deserialize, Serialize};

use crate::eval::SampleRecord;
use crate::eval::metrics::{Summary, summarise};

/// One table row.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Row {
    /// Missing parts.
    pub k: usize,
    /// Toolkit, or the Table 3 group.
    pub group: String,
    /// Share of the k-sample set in this group (Table 3), else 1.
    pub proportion: f64,
    /// The averages.
    pub summary: Summary,
    /// Half-widths of the 95 % intervals of MA, PA and CA over the row's samples (absent from
    /// tables written before they were reported: NaN).
    #[serde(default)]
    pub ci95: Ci95,
}

/// Half-widths of 95 % confidence intervals of the mean over samples, normal approximation:
/// `1.96 · s / √n` with `s` the sample standard deviation of the per-sample values (a small
/// set such as real-dev's 28 chair samples gives MA ± 18 points: read figures with it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ci95 {
    /// MA's half-width.
    #[serde(deserialize_with = "nan_if_null")]
    pub ma: f64,
    /// PA's half-width.
    #[serde(deserialize_with = "nan_if_null")]
    pub pa: f64,
    /// CA's half-width, over the samples that have a CA.
    #[serde(deserialize_with = "nan_if_null")]
    pub ca: f64,
}

impl Default for Ci95 {
    fn default() -> Self {
        Ci95 {
            ma: f64::NAN,
            pa: f64::NAN,
            ca: f64::NAN,
        }
    }
}

/// JSON writes NaN as `null`; read it back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// The half-width `1.96 · s / √n` of the 95 % interval of the mean of `values` (NaN for fewer
/// than two values).
pub fn half_width_95(values: &[f64]) -> f64 {
    let n = values.len();
    if n < 2 {
        return f64::NAN;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    1.96 * (var / n as f64).sqrt()
}

/// [`Ci95`] of a set of per-sample metrics.
pub fn ci95<'a>(
    metrics: impl IntoIterator<Item = &'a crate::eval::metrics::SampleMetrics>,
) -> Ci95 {
    let all: Vec<_> = metrics.into_iter().collect();
    let of = |f: &dyn Fn(&crate::eval::metrics::SampleMetrics) -> Option<f64>| {
        half_width_95(&all.iter().filter_map(|m| f(m)).collect::<Vec<_>>())
    };
    Ci95 {
        ma: of(&|m| Some(m.ma)),
        pa: of(&|m| Some(m.pa)),
        ca: of(&|m| m.ca),
    }
}

impl Row {
    /// The setting this row was evaluated with, e.g. `k = 1 original (260 samples)`: two
    /// tables with the same settings are evaluations of the same samples.
    pub fn setting(&self) -> String {
        format!(
            "k = {} {} ({} samples)",
            self.k, self.group, self.summary.samples
        )
    }
}

/// Table 1 rows.
pub fn table1(records: &[SampleRecord]) -> Vec<Row> {
    let mut keys: Vec<(usize, &str)> = records.iter().map(|r| (r.k, r.toolkit_kind)).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|(k, t)| Row {
            k,
            group: t.to_string(),
            proportion: 1.0,
            summary: summarise(
                records
                    .iter()
                    .filter(|r| r.k == k && r.toolkit_kind == t)
                    .map(|r| &r.metrics),
            ),
            ci95: ci95(
                records
                    .iter()
                    .filter(|r| r.k == k && r.toolkit_kind == t)
                    .map(|r| &r.metrics),
            ),
        })
        .collect()
}

/// Table 3 rows (k = 2, per toolkit, identical vs non-identical pairs).
pub fn table3(records: &[SampleRecord]) -> Vec<Row> {
    let mut out = Vec::new();
    let mut kinds: Vec<&str> = records
        .iter()
        .filter(|r| r.k == 2)
        .map(|r| r.toolkit_kind)
        .collect();
    kinds.sort();
    kinds.dedup();
    for t in kinds {
        let all: Vec<&SampleRecord> = records
            .iter()
            .filter(|r| r.k == 2 && r.toolkit_kind == t)
            .collect();
        for (name, ident) in [("identical", true), ("non-identical", false)] {
            let group: Vec<&SampleRecord> = all
                .iter()
                .copied()
                .filter(|r| r.identical == ident)
                .collect();
            out.push(Row {
                k: 2,
                group: format!("{t} / {name}"),
                proportion: group.len() as f64 / all.len().max(1) as f64,
                summary: summarise(group.iter().map(|r| &r.metrics)),
                ci95: ci95(group.iter().map(|r| &r.metrics)),
            });
        }
    }
    out
}

fn pct(x: f64) -> String {
    if x.is_nan() {
        "n/a".into()
    } else {
        format!("{:.2}", 100.0 * x)
    }
}

/// A Markdown header line and its separator.
fn header(line: &str) -> String {
    let columns = line.matches('|').count() - 1;
    format!("{line}\n{}|\n", "|---".repeat(columns))
}

/// Markdown in the paper's layout.
pub fn markdown(rows: &[Row], with_proportion: bool) -> String {
    let mut s = String::new();
    if with_proportion {
        s.push_str(
            header(
                "| k | pair | prop. | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ | samples | ± 95 % MA / PA |",
            )
            .as_str(),
        );
    } else {
        s.push_str(
            header(
                "| k | toolkit | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ | samples | ± 95 % MA / PA |",
            )
            .as_str(),
        );
    }
    for r in rows {
        let m = &r.summary;
        let prop = if with_proportion {
            format!(" {} |", pct(r.proportion))
        } else {
            String::new()
        };
        s.push_str(&format!(
            "| {} | {} |{} {} | {:.4} | {:.4} | {} | {} | {} | {} / {} |\n",
            r.k,
            r.group,
            prop,
            pct(m.ma),
            m.scd,
            m.scd_added,
            pct(m.pa),
            pct(m.ca),
            m.samples,
            pct(r.ci95.ma),
            pct(r.ci95.pa)
        ));
    }
    s
}

/// CSV with a header.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from("k,group,proportion,samples,ma,scd,scd_added,pa,ca\n");
    for r in rows {
        let m = &r.summary;
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            r.k, r.group, r.proportion, m.samples, m.ma, m.scd, m.scd_added, m.pa, m.ca
        ));
    }
    s
}

/// Runs side by side (`fit-eval --compare`): the rows of each, labelled with its name.
pub fn compare_markdown(runs: &[(String, Vec<Row>)], with_proportion: bool) -> String {
    let mut s = if with_proportion {
        header("| run | k | pair | prop. | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ | samples |")
    } else {
        header("| run | k | toolkit | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ | samples |")
    };
    // Rows grouped by (k, toolkit) so the runs of one setting sit together, as in the paper.
    let mut keys: Vec<(usize, String)> = runs
        .iter()
        .flat_map(|(_, rows)| rows.iter().map(|r| (r.k, r.group.clone())))
        .collect();
    keys.sort();
    keys.dedup();
    for (k, group) in keys {
        for (name, rows) in runs {
            for r in rows.iter().filter(|r| r.k == k && r.group == group) {
                let m = &r.summary;
                let prop = if with_proportion {
                    format!(" {} |", pct(r.proportion))
                } else {
                    String::new()
                };
                s.push_str(&format!(
                    "| {name} | {k} | {group} |{prop} {} | {:.4} | {:.4} | {} | {} | {} |\n",
                    pct(m.ma),
                    m.scd,
                    m.scd_added,
                    pct(m.pa),
                    pct(m.ca),
                    m.samples
                ));
            }
        }
    }
    s
}

/// CSV of [`compare_markdown`]'s rows.
pub fn compare_csv(runs: &[(String, Vec<Row>)]) -> String {
    let mut s = String::from("run,k,group,proportion,samples,ma,scd,scd_added,pa,ca\n");
    for (name, rows) in runs {
        for r in rows {
            let m = &r.summary;
            s.push_str(&format!(
                "{name},{},{},{},{},{},{},{},{},{}\n",
                r.k, r.group, r.proportion, m.samples, m.ma, m.scd, m.scd_added, m.pa, m.ca
            ));
        }
    }
    s
}

/// The variant a run name belongs to: `NAME-seedS` → `NAME` (other names are their own).
pub(crate) fn variant_of(run: &str) -> &str {
    match run.rsplit_once("-seed") {
        Some((name, seed)) if !seed.is_empty() && seed.bytes().all(|b| b.is_ascii_digit()) => name,
        _ => run,
    }
}

/// Mean and sample standard deviation (0 for one value; NaN values are left out, and a
/// column with none left is NaN).
pub(crate) fn mean_std(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// One row of a table over seeds: a variant's (k, group) with each metric's mean and std.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedRow {
    /// The variant (run names without `-seedS`).
    pub variant: String,
    /// Missing parts.
    pub k: usize,
    /// Toolkit or Table 3 group.
    pub group: String,
    /// Runs (seeds) averaged.
    pub seeds: usize,
    /// The group's share of the k-samples (Table 3), averaged over the seeds: the same in
    /// every seed, whose test samples are the same.
    pub proportion: f64,
    /// `(mean, std)` of MA, SCD, SCD added, PA, CA over the seeds.
    pub metrics: [(f64, f64); 5],
}

/// Groups runs named `NAME-seedS` by `NAME` and summarises each (k, group) over the seeds.
pub fn over_seeds(runs: &[(String, Vec<Row>)]) -> Vec<SeedRow> {
    let mut out: Vec<SeedRow> = Vec::new();
    let mut keys: Vec<(String, usize, String)> = Vec::new();
    for (name, rows) in runs {
        for r in rows {
            let key = (variant_of(name).to_string(), r.k, r.group.clone());
            if !keys.contains(&key) {
                keys.push(key);
            }
        }
    }
    for (variant, k, group) in keys {
        let matching: Vec<&Row> = runs
            .iter()
            .filter(|(name, _)| variant_of(name) == variant)
            .flat_map(|(_, rows)| rows.iter().filter(|r| r.k == k && r.group == group))
            .collect();
        let rows: Vec<&Summary> = matching.iter().map(|r| &r.summary).collect();
        let col = |f: fn(&Summary) -> f64| mean_std(&rows.iter().map(|s| f(s)).collect::<Vec<_>>());
        out.push(SeedRow {
            variant,
            k,
            group,
            seeds: rows.len(),
            proportion: mean_std(&matching.iter().map(|r| r.proportion).collect::<Vec<_>>()).0,
            metrics: [
                col(|s| s.ma),
                col(|s| s.scd),
                col(|s| s.scd_added),
                col(|s| s.pa),
                col(|s| s.ca),
            ],
        });
    }
    out.sort_by(|a, b| (a.k, &a.group).cmp(&(b.k, &b.group)));
    out
}

/// [`over_seeds`] as Markdown: `mean ± std` (percentages but for the two SCD columns).
pub fn over_seeds_markdown(rows: &[SeedRow], with_proportion: bool) -> String {
    let mut s = if with_proportion {
        header("| run | k | pair | seeds | prop. | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ |")
    } else {
        header("| run | k | toolkit | seeds | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ |")
    };
    let pm = |(m, d): (f64, f64), pct: bool| {
        if m.is_nan() {
            "n/a".to_string()
        } else if pct {
            format!("{:.2} ± {:.2}", 100.0 * m, 100.0 * d)
        } else {
            format!("{m:.4} ± {d:.4}")
        }
    };
    for r in rows {
        let [ma, scd, scd_added, pa, ca] = r.metrics;
        let prop = if with_proportion {
            format!(" {} |", pct(r.proportion))
        } else {
            String::new()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} |{prop} {} | {} | {} | {} | {} |\n",
            r.variant,
            r.k,
            r.group,
            r.seeds,
            pm(ma, true),
            pm(scd, false),
            pm(scd_added, false),
            pm(pa, true),
            pm(ca, true)
        ));
    }
    s
}

/// CSV of [`over_seeds`]: mean and std columns.
pub fn over_seeds_csv(rows: &[SeedRow]) -> String {
    let mut s = String::from(
        "run,k,group,seeds,proportion,ma,ma_std,scd,scd_std,scd_added,scd_added_std,pa,pa_std,ca,\
         ca_std\n",
    );
    for r in rows {
        let cols: Vec<String> = r.metrics.iter().map(|(m, d)| format!("{m},{d}")).collect();
        s.push_str(&format!(
            "{},{},{},{},{},{}\n",
            r.variant,
            r.k,
            r.group,
            r.seeds,
            r.proportion,
            cols.join(",")
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(k: usize, group: &str, ma: f64) -> Row {
        Row {
            k,
            group: group.into(),
            proportion: 1.0,
            summary: Summary {
                ma,
                scd: 0.001,
                scd_l1: 0.01,
                scd_added: 0.01,
                pa: 0.5,
                ca: f64::NAN,
                samples: 10,
            },
            ci95: Ci95::default(),
        }
    }

    #[test]
    fn the_95_interval_by_hand() {
        // 0, 1, 0, 1: mean ½, sample variance 1/3, half-width 1.96 · √(1/12) = 0.565 80.
        let w = half_width_95(&[0.0, 1.0, 0.0, 1.0]);
        assert!((w - 1.96 * (1.0f64 / 12.0).sqrt()).abs() < 1e-12, "{w}");
        assert!(half_width_95(&[1.0]).is_nan());
        assert_eq!(half_width_95(&[0.3, 0.3, 0.3]), 0.0);
    }

    #[test]
    fn comparison_groups_settings_and_labels_runs() {
        let runs = vec![
            (
                "fit".to_string(),
                vec![row(1, "original", 0.9), row(2, "original", 0.7)],
            ),
            ("random".to_string(), vec![row(1, "original", 0.2)]),
        ];
        let md = compare_markdown(&runs, false);
        let lines: Vec<&str> = md.lines().skip(2).collect();
        assert_eq!(
            lines,
            [
                "| fit | 1 | original | 90.00 | 0.0010 | 0.0100 | 50.00 | n/a | 10 |",
                "| random | 1 | original | 20.00 | 0.0010 | 0.0100 | 50.00 | n/a | 10 |",
                "| fit | 2 | original | 70.00 | 0.0010 | 0.0100 | 50.00 | n/a | 10 |"
            ]
        );
        assert_eq!(compare_csv(&runs).lines().count(), 4);
    }

    #[test]
    fn seeds_are_grouped_by_variant_with_mean_and_sample_std() {
        assert_eq!(variant_of("fit-seed2"), "fit");
        assert_eq!(variant_of("fit-seedling"), "fit-seedling");
        assert_eq!(variant_of("random"), "random");
        let runs = vec![
            ("fit-seed0".to_string(), vec![row(1, "original", 0.8)]),
            ("fit-seed1".to_string(), vec![row(1, "original", 0.9)]),
            ("fit-seed2".to_string(), vec![row(1, "original", 1.0)]),
            ("random".to_string(), vec![row(1, "original", 0.2)]),
        ];
        let rows = over_seeds(&runs);
        assert_eq!(rows.len(), 2);
        let fit = rows.iter().find(|r| r.variant == "fit").unwrap();
        assert_eq!(fit.seeds, 3);
        // Mean 0.9, sample std of {0.8, 0.9, 1.0} = 0.1.
        assert!((fit.metrics[0].0 - 0.9).abs() < 1e-12 && (fit.metrics[0].1 - 0.1).abs() < 1e-12);
        // CA is NaN in every seed: n/a, not 0.
        assert!(fit.metrics[4].0.is_nan());
        let md = over_seeds_markdown(&rows, false);
        assert!(
            md.contains("| fit | 1 | original | 3 | 90.00 ± 10.00 |"),
            "{md}"
        );
        assert!(
            md.contains("| random | 1 | original | 1 | 20.00 ± 0.00 |"),
            "{md}"
        );
        assert_eq!(mean_std(&[f64::NAN, 2.0]), (2.0, 0.0));
    }

    #[test]
    fn table3_over_seeds_keeps_each_pair_kind_with_its_proportion() {
        let pair = |group: &str, proportion: f64, ma: f64| Row {
            proportion,
            ..row(2, group, ma)
        };
        let runs: Vec<(String, Vec<Row>)> = [(0.6, 0.4), (0.8, 0.2)]
            .iter()
            .enumerate()
            .map(|(s, &(ident, other))| {
                (
                    format!("fit-seed{s}"),
                    vec![
                        pair("original / identical", 0.25, ident),
                        pair("original / non-identical", 0.75, other),
                    ],
                )
            })
            .collect();
        let rows = over_seeds(&runs);
        assert_eq!(rows.len(), 2);
        let md = over_seeds_markdown(&rows, true);
        // Mean 0.7, sample std of {0.6, 0.8} = 0.1414; the proportion as the runs give it.
        assert!(
            md.contains("| fit | 2 | original / identical | 2 | 25.00 | 70.00 ± 14.14 |"),
            "{md}"
        );
        assert!(
            md.contains("| fit | 2 | original / non-identical | 2 | 75.00 | 30.00 ± 14.14 |"),
            "{md}"
        );
        let csv = over_seeds_csv(&rows);
        assert!(
            csv.starts_with("run,k,group,seeds,proportion,ma,ma_std,"),
            "{csv}"
        );
        assert!(csv.contains("fit,2,original / identical,2,0.25,"), "{csv}");
    }
}
