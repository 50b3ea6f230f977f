//! The run's own record of each epoch: `OUT/metrics.csv` (loss terms and validation metrics,
//! one row per epoch; validation PA by the missing part's semantic class in `val_pa.CLASS`
//! columns), `OUT/curves.png` and `OUT/fig3b.png` (PA by class, the paper's Fig. 3(b)), all
//! rewritten atomically when an epoch ends.
//! It is a burn-train [`MetricLogger`] fed with the epoch values of `train::run_metrics`;
//! burn's own per-iteration logs sit beside it in `OUT/train` and `OUT/valid`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use burn::train::logger::MetricLogger;
use burn::train::metric::store::{EpochSummary, MetricsUpdate, Split};
use burn::train::metric::{MetricDefinition, MetricId, NumericEntry};

use fit_model::loss::LossTerms;

use crate::eval::metrics::Summary;

/// One row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct EpochRow {
    /// 1-based epoch.
    pub epoch: usize,
    /// Mean loss terms over the epoch's assemblies.
    pub loss: LossTerms,
    /// Validation metrics (k = 1, original toolkit).
    pub val: Summary,
    /// Wall-clock seconds of the epoch (training + validation).
    pub seconds: f64,
    /// Validation PA by the semantic class of the missing part (k = 1 samples), in the
    /// vocabulary's order; classes without a validation sample are left out.
    pub pa_by_class: Vec<(String, f64)>,
}

/// The prefix of the per-class PA columns of `metrics.csv`.
const CLASS_COLUMN: &str = "val_pa.";

const CSV_HEADER: &str = "epoch,loss,l_c,l_t,l_r,l_s,l_sym,val_ma,val_scd,val_pa,val_ca,val_samples,seconds,l_rank,l_rmat";

impl EpochRow {
    fn csv(&self) -> String {
        let (l, v) = (&self.loss, &self.val);
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{:.2},{},{}",
            self.epoch,
            l.total,
            l.classification,
            l.translation,
            l.rotation,
            l.shape,
            l.symmetry,
            v.ma,
            v.scd,
            v.pa,
            v.ca,
            v.samples,
            self.seconds,
            l.ranking,
            l.rotation_matrix
        )
    }
}

/// The coarse class of a PartNet semantic path, the level the paper's Fig. 3(b) plots: the
/// level below the category without its prefix (`chair/chair_base/regular_leg_base/leg` →
/// `base`, `chair/chair_arm` → `arm`); a name without a level below is kept.
pub fn coarse_class(name: &str) -> &str {
    let mut levels = name.split('/');
    let (Some(category), Some(level)) = (levels.next(), levels.next()) else {
        return name;
    };
    level
        .strip_prefix(category)
        .and_then(|l| l.strip_prefix('_'))
        .unwrap_or(level)
}

/// `(class index, mean PA, samples)` of the fine classes (indices into `names`) → PA by coarse
/// class (weighted by samples), in the order the coarse classes first appear in `names`.
fn coarse_classes(names: &[String], fine: &[(i64, f64, usize)]) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64, usize)> = Vec::new();
    for &(c, pa, n) in fine {
        let Some(name) = usize::try_from(c).ok().and_then(|c| names.get(c)) else {
            continue;
        };
        let coarse = coarse_class(name);
        match out.iter_mut().find(|(k, _, _)| k == coarse) {
            Some(e) => {
                e.1 += pa * n as f64;
                e.2 += n;
            }
            None => out.push((coarse.to_string(), pa * n as f64, n)),
        }
    }
    let order = |k: &str| names.iter().position(|n| coarse_class(n) == k);
    out.sort_by_key(|(k, _, _)| order(k));
    out.into_iter()
        .map(|(k, sum, n)| (k, sum / n as f64))
        .collect()
}

/// The classes of any row's PA by class, in the order they first appear.
pub(crate) fn classes_of(rows: &[EpochRow]) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for (c, _) in rows.iter().flat_map(|r| &r.pa_by_class) {
        if !out.contains(&c.as_str()) {
            out.push(c);
        }
    }
    out
}

/// Writes `rows` as `metrics.csv`: the fixed columns, then one `val_pa.CLASS` per class any
/// row has (empty where a row has none).
pub fn write_rows(path: &Path, rows: &[EpochRow]) -> Result<(), fit_data::DataError> {
    let classes = classes_of(rows);
    let mut text = String::from(CSV_HEADER);
    for c in &classes {
        text.push_str(&format!(",{CLASS_COLUMN}{c}"));
    }
    text.push('\n');
    for r in rows {
        text.push_str(&r.csv());
        for c in &classes {
            text.push(',');
            if let Some((_, pa)) = r.pa_by_class.iter().find(|(n, _)| n == c) {
                text.push_str(&pa.to_string());
            }
        }
        text.push('\n');
    }
    fit_data::io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

/// The rows of a `metrics.csv` up to `epoch` (a resumed run continues the file).
pub fn read_rows(path: &Path, epoch: usize) -> Vec<EpochRow> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    // The per-class columns come after the fixed ones (files from before them have none).
    let classes: Vec<(usize, &str)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| Some((i, h.strip_prefix(CLASS_COLUMN)?)))
        .collect();
    let fixed = classes.first().map_or(header.len(), |(i, _)| *i);
    lines
        .filter_map(|line| {
            let f: Vec<f64> = line
                .split(',')
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            // 13 or 14 fixed columns: a file from before L_rank or L_R (each appended last so
            // older readers still work).
            if !(13..=15).contains(&fixed) || f.len() != header.len() || f[0] as usize > epoch {
                return None;
            }
            let pa_by_class = classes
                .iter()
                .filter(|(i, _)| f[*i].is_finite())
                .map(|(i, c)| (c.to_string(), f[*i]))
                .collect();
            Some(EpochRow {
                epoch: f[0] as usize,
                loss: LossTerms {
                    total: f[1],
                    classification: f[2],
                    translation: f[3],
                    rotation: f[4],
                    shape: f[5],
                    symmetry: f[6],
                    ranking: f.get(13).copied().unwrap_or(0.0),
                    rotation_matrix: f.get(14).copied().unwrap_or(0.0),
                },
                val: Summary {
                    ma: f[7],
                    scd: f[8],
                    scd_l1: f64::NAN,
                    scd_added: f64::NAN,
                    pa: f[9],
                    ca: f[10],
                    samples: f[11] as usize,
                },
                seconds: f[12],
                pa_by_class,
            })
        })
        .collect()
}

/// The `metrics.csv` / `curves.png` logger. Its rows are shared so the trainer can report
/// them when the run ends.
pub struct RunLog {
    out: PathBuf,
    names: HashMap<MetricId, String>,
    finals: HashMap<(String, String), f64>,
    val_samples: usize,
    rows: Arc<Mutex<Vec<EpochRow>>>,
    /// The validation set's semantic classes (the manifest's vocabulary).
    classes: Vec<String>,
    /// The last `ClassPa` text of this epoch's validation.
    class_pa: Option<String>,
    epoch_started: Instant,
    /// First error writing the files (reported when the run ends).
    pub error: Arc<Mutex<Option<String>>>,
}

impl RunLog {
    /// A log continuing `rows` (empty for a fresh run); `classes` names the validation set's
    /// semantic classes.
    pub fn new(out: &Path, rows: Vec<EpochRow>, val_samples: usize, classes: Vec<String>) -> Self {
        RunLog {
            out: out.to_path_buf(),
            names: HashMap::new(),
            finals: HashMap::new(),
            val_samples,
            rows: Arc::new(Mutex::new(rows)),
            classes,
            class_pa: None,
            epoch_started: Instant::now(),
            error: Arc::new(Mutex::new(None)),
        }
    }

    /// The rows so far (shared with the logger while it runs).
    pub fn rows(&self) -> Arc<Mutex<Vec<EpochRow>>> {
        self.rows.clone()
    }

    fn get(&self, split: &str, name: &str) -> f64 {
        self.finals
            .get(&(split.to_string(), name.to_string()))
            .copied()
            .unwrap_or(f64::NAN)
    }

    fn end_epoch(&mut self, epoch: usize) {
        let t = |n| self.get("train", n);
        let v = |n| self.get("valid", n);
        let row = EpochRow {
            epoch,
            loss: LossTerms {
                total: t("loss"),
                classification: t("l_c"),
                translation: t("l_t"),
                rotation: t("l_r"),
                shape: t("l_s"),
                symmetry: t("l_sym"),
                ranking: t("l_rank"),
                rotation_matrix: t("l_rmat"),
            },
            val: Summary {
                ma: v("val_ma"),
                scd: v("val_scd"),
                // Not tracked per epoch (fit-eval reports it).
                scd_l1: f64::NAN,
                scd_added: f64::NAN,
                pa: v("val_pa"),
                ca: v("val_ca"),
                samples: self.val_samples,
            },
            seconds: self.epoch_started.elapsed().as_secs_f64(),
            pa_by_class: coarse_classes(
                &self.classes,
                &self
                    .class_pa
                    .take()
                    .map(|t| crate::train::run_metrics::parse_class_pa(&t))
                    .unwrap_or_default(),
            ),
        };
        self.epoch_started = Instant::now();
        self.finals.clear();
        let mut rows = self.rows.lock().unwrap_or_else(|e| e.into_inner());
        rows.retain(|r| r.epoch < epoch);
        rows.push(row);
        let written = write_rows(&self.out.join("metrics.csv"), &rows)
            .map_err(|e| format!("{}: {e}", self.out.join("metrics.csv").display()));
        let drawn = written.and_then(|()| {
            crate::plot::write_png(&rows, &self.out.join("curves.png"))
                .map_err(|e| format!("{e:#}"))?;
            if rows.iter().any(|r| !r.pa_by_class.is_empty()) {
                crate::plot::write_fig3b_png(
                    std::slice::from_ref(&*rows),
                    &self.out.join("fig3b.png"),
                )
                .map_err(|e| format!("{e:#}"))?;
            }
            Ok(())
        });
        if let Err(e) = drawn {
            self.error
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get_or_insert(e);
        }
    }
}

impl MetricLogger for RunLog {
    fn log(&mut self, update: MetricsUpdate, _epoch: usize, split: &Split) {
        // Each update carries the epoch's sums so far; the last, at the epoch's end, all.
        for u in &update.entries {
            let name = self.names.get(&u.metric_id).map(String::as_str);
            if *split == Split::Valid && name == Some(crate::train::run_metrics::CLASS_PA) {
                self.class_pa = Some(u.serialized_entry.serialized.clone());
            }
        }
        for u in update.entries_numeric {
            if let (Some(NumericEntry::Final(value)), Some(name)) =
                (&u.numeric_entry, self.names.get(&u.entry.metric_id))
            {
                self.finals
                    .insert((split.to_string(), name.clone()), *value);
            }
        }
    }

    fn read_numeric(
        &mut self,
        name: &str,
        _epoch: usize,
        _split: &Split,
    ) -> Result<Vec<NumericEntry>, String> {
        // burn's file logger, registered beside this one, answers these queries.
        Err(format!("{name}: not kept by the metrics.csv logger"))
    }

    fn log_metric_definition(&mut self, definition: MetricDefinition) {
        self.names
            .insert(definition.metric_id.clone(), definition.name.to_string());
    }

    fn log_epoch_summary(&mut self, summary: EpochSummary) {
        // Validation ends each epoch.
        if summary.split == Split::Valid {
            self.end_epoch(summary.epoch_number);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(epoch: usize, classes: &[(&str, f64)]) -> EpochRow {
        EpochRow {
            epoch,
            loss: LossTerms {
                total: 1.5 / epoch as f64,
                ..Default::default()
            },
            val: Summary {
                ma: 0.5,
                scd: 0.01,
                scd_l1: f64::NAN,
                scd_added: f64::NAN,
                pa: 0.25,
                ca: 0.125,
                samples: 40,
            },
            seconds: 2.5,
            pa_by_class: classes.iter().map(|(c, v)| (c.to_string(), *v)).collect(),
        }
    }

    #[test]
    fn fine_classes_add_up_to_coarse_ones_weighted_by_samples() {
        assert_eq!(
            coarse_class("chair/chair_base/regular_leg_base/leg"),
            "base"
        );
        assert_eq!(coarse_class("chair/chair_arm"), "arm");
        assert_eq!(coarse_class("table/tabletop"), "tabletop");
        assert_eq!(coarse_class("leg"), "leg");
        let names: Vec<String> = [
            "chair/chair_seat",
            "chair/chair_base/leg",
            "chair/chair_base/wheel",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        // Legs 1.0 over 3 samples and wheels 0.0 over 1: base 0.75; the seat alone 0.5; an
        // index outside the vocabulary counts nowhere.
        let got = coarse_classes(
            &names,
            &[(2, 0.0, 1), (1, 1.0, 3), (0, 0.5, 2), (7, 1.0, 9)],
        );
        assert_eq!(got, [("seat".to_string(), 0.5), ("base".to_string(), 0.75)]);
    }

    /// Written and read back, PA by class included (a class a row lacks stays absent); a file
    /// of the fixed columns alone, as older runs wrote it, reads with none.
    #[test]
    fn metrics_csv_reads_back_what_it_wrote() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("metrics.csv");
        let rows = vec![
            row(1, &[("leg", 0.5)]),
            row(2, &[("leg", 0.75), ("back", 0.125)]),
        ];
        write_rows(&path, &rows).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.lines()
                .next()
                .unwrap()
                .ends_with(",val_pa.leg,val_pa.back"),
            "{text}"
        );
        let back = read_rows(&path, usize::MAX);
        assert_eq!(back.len(), 2);
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!((a.epoch, &a.pa_by_class), (b.epoch, &b.pa_by_class));
            assert_eq!(
                (a.loss.total, a.val.pa, a.seconds),
                (b.loss.total, b.val.pa, b.seconds)
            );
        }
        assert_eq!(read_rows(&path, 1).len(), 1, "up to the epoch asked for");
        let fixed: String = text
            .lines()
            .map(|l| l.split(',').take(15).collect::<Vec<_>>().join(",") + "\n")
            .collect();
        std::fs::write(&path, fixed).unwrap();
        let old = read_rows(&path, usize::MAX);
        assert_eq!(old.len(), 2);
        assert!(old.iter().all(|r| r.pa_by_class.is_empty()));
    }
}
