//! The run's own record of each epoch: `OUT/metrics.csv` (loss terms and validation metrics,
//! one row per epoch) and `OUT/curves.png`, both rewritten atomically when an epoch ends.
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
}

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

/// Writes `rows` as `metrics.csv`.
pub fn write_rows(path: &Path, rows: &[EpochRow]) -> Result<(), fit_data::DataError> {
    let mut text = String::from(CSV_HEADER);
    text.push('\n');
    for r in rows {
        text.push_str(&r.csv());
        text.push('\n');
    }
    fit_data::io::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

/// The rows of a `metrics.csv` up to `epoch` (a resumed run continues the file).
pub fn read_rows(path: &Path, epoch: usize) -> Vec<EpochRow> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    text.lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<f64> = line
                .split(',')
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                .collect();
            // 13 or 14 columns: a file from before L_rank or L_R (each appended last so
            // older readers still work).
            if !(13..=15).contains(&f.len()) || f[0] as usize > epoch {
                return None;
            }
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
    epoch_started: Instant,
    /// First error writing the files (reported when the run ends).
    pub error: Arc<Mutex<Option<String>>>,
}

impl RunLog {
    /// A log continuing `rows` (empty for a fresh run).
    pub fn new(out: &Path, rows: Vec<EpochRow>, val_samples: usize) -> Self {
        RunLog {
            out: out.to_path_buf(),
            names: HashMap::new(),
            finals: HashMap::new(),
            val_samples,
            rows: Arc::new(Mutex::new(rows)),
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
                .map_err(|e| format!("{e:#}"))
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
