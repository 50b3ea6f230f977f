//! What `fit-train` shows while burn-train runs: an indicatif bar per split with the running
//! loss, and one line per epoch with its loss terms and validation metrics. `--quiet` uses the
//! same renderer with nothing drawn.

use std::collections::HashMap;

use burn::train::LearnerSummary;
use burn::train::logger::{EvaluationProgressLogger, TrainingProgressLogger};
use burn::train::metric::{MetricDefinition, MetricId, NumericEntry};
use burn::train::renderer::{
    EvaluationName, MetricState, MetricsRenderer, MetricsRendererEvaluation,
    MetricsRendererTraining,
};
use indicatif::ProgressBar;

/// The progress renderer.
pub struct BarRenderer {
    show: bool,
    names: HashMap<MetricId, String>,
    last: HashMap<(bool, String), f64>,
    bar: ProgressBar,
    epoch: usize,
    epochs: usize,
    split: String,
}

impl BarRenderer {
    /// A renderer that draws when `show` is set.
    pub fn new(show: bool) -> Self {
        BarRenderer {
            show,
            names: HashMap::new(),
            last: HashMap::new(),
            bar: ProgressBar::hidden(),
            epoch: 1,
            epochs: 0,
            split: String::new(),
        }
    }

    fn record(&mut self, valid: bool, state: MetricState) {
        if let MetricState::Numeric(entry, Some(value)) = state
            && let Some(name) = self.names.get(&entry.metric_id)
        {
            let v = match value {
                NumericEntry::Value(v) | NumericEntry::Final(v) => v,
                NumericEntry::Aggregated {
                    aggregated_value, ..
                } => aggregated_value,
            };
            self.last.insert((valid, name.clone()), v);
            if !valid && name == "loss" {
                self.bar.set_message(format!("loss {v:.4}"));
            }
        }
    }

    fn value(&self, valid: bool, name: &str) -> f64 {
        self.last
            .get(&(valid, name.to_string()))
            .copied()
            .unwrap_or(f64::NAN)
    }
}

impl MetricsRendererTraining for BarRenderer {
    fn update_train(&mut self, state: MetricState) {
        self.record(false, state);
    }

    fn update_valid(&mut self, state: MetricState) {
        self.record(true, state);
    }

    fn on_train_end(
        &mut self,
        _summary: Option<LearnerSummary>,
    ) -> Result<(), Box<dyn core::error::Error>> {
        Ok(())
    }
}

impl MetricsRendererEvaluation for BarRenderer {
    fn update_test(&mut self, _name: EvaluationName, _state: MetricState) {}
}

impl TrainingProgressLogger for BarRenderer {
    fn start(
        &mut self,
        total_epochs: usize,
        starting_epoch: usize,
        _total_items: Option<usize>,
        _label: Option<&str>,
    ) {
        self.epochs = total_epochs;
        self.epoch = starting_epoch;
    }

    fn update_epoch(&mut self, epoch: usize) {
        self.epoch = epoch + 1;
    }

    fn start_split(&mut self, split: &str, total_items: usize) {
        self.split = split.to_string();
        let prefix = if split == "train" {
            format!("epoch {}/{}", self.epoch, self.epochs)
        } else {
            "validate".to_string()
        };
        self.bar = fit_data::cli::progress_bar(
            total_items as u64,
            self.show,
            "{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})",
        );
        self.bar.set_prefix(prefix);
    }

    fn update_split(&mut self, items_processed: usize) {
        self.bar.set_position(items_processed as u64);
    }

    fn end_split(&mut self) {
        self.bar.finish_and_clear();
        if self.show && self.split == "valid" {
            let (t, v) = (|n| self.value(false, n), |n| self.value(true, n));
            // L_rank only when it is on (a weight of 0 logs nothing for it).
            let rank = t("l_rank");
            let rank = if rank > 0.0 {
                format!(" rank {rank:.4}")
            } else {
                String::new()
            };
            eprintln!(
                "epoch {:>4}: loss {:.4} (c {:.4}{rank} t {:.5} r {:.5} s {:.5} sym {:.5})  val MA {:.3} PA {:.3}",
                self.epoch,
                t("loss"),
                t("l_c"),
                t("l_t"),
                t("l_r"),
                t("l_s"),
                t("l_sym"),
                v("val_ma"),
                v("val_pa")
            );
        }
    }

    fn end(&mut self) {
        self.bar.finish_and_clear();
    }

    fn log_event_training(&mut self, _event: String) {}
}

impl EvaluationProgressLogger for BarRenderer {
    fn start_global_progress(&mut self, _total_tests: usize) {}
    fn start_test(&mut self, _name: &str, _total_items: usize) {}
    fn update_test_progress(&mut self, _items_processed: usize) {}
    fn end_test(&mut self) {}
    fn end_global_progress(&mut self) {}
    fn log_event_evaluation(&mut self, _event: String) {}
}

impl MetricsRenderer for BarRenderer {
    fn manual_close(&mut self) {}

    fn register_metric(&mut self, definition: MetricDefinition) {
        self.names
            .insert(definition.metric_id.clone(), definition.name.to_string());
    }
}
