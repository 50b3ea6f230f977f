//! The numbers burn-train tracks per epoch: the loss terms of the training steps and the
//! validation MA / SCD / PA / CA. Each is a weighted mean (by assemblies for the loss, by
//! samples for the metrics; CA over the samples that have contact pairs), so an epoch's value
//! is exactly the per-sample average `fit-eval` reports.

use std::marker::PhantomData;
use std::sync::Arc;

use burn::tensor::TensorReadError;
use burn::train::metric::state::{FormatOptions, NumericMetricState};
use burn::train::metric::{
    Adaptor, Metric, MetricAttributes, MetricMetadata, MetricName, Numeric, NumericAttributes,
    NumericEntry, SerializedEntry,
};

use crate::train::trainee::{TrainStepOutput, ValStepOutput};

/// A weighted value: `value` averaged over `count` units.
#[derive(Debug, Clone, Copy)]
pub struct Mean<K> {
    /// The mean over this update's units.
    pub value: f64,
    /// How many units (0 = nothing to add).
    pub count: usize,
    _kind: PhantomData<K>,
}

impl<K> Mean<K> {
    fn new(value: f64, count: usize) -> Self {
        Mean {
            value,
            count,
            _kind: PhantomData,
        }
    }
}

/// One tracked quantity.
pub trait Quantity: Send + Sync + Clone + 'static {
    /// Its name in burn-train's logs (and the CSV column it feeds).
    const NAME: &'static str;
    /// Whether higher is better.
    const HIGHER_IS_BETTER: bool;
}

/// The epoch mean of a [`Quantity`].
#[derive(Clone)]
pub struct MeanMetric<K: Quantity> {
    name: MetricName,
    state: NumericMetricState,
    _kind: PhantomData<K>,
}

impl<K: Quantity> Default for MeanMetric<K> {
    fn default() -> Self {
        MeanMetric {
            name: Arc::new(K::NAME.to_string()),
            state: NumericMetricState::default(),
            _kind: PhantomData,
        }
    }
}

impl<K: Quantity> Metric for MeanMetric<K> {
    type Input = Mean<K>;

    fn name(&self) -> MetricName {
        self.name.clone()
    }

    fn attributes(&self) -> MetricAttributes {
        NumericAttributes {
            unit: None,
            higher_is_better: K::HIGHER_IS_BETTER,
        }
        .into()
    }

    fn update(
        &mut self,
        item: &Mean<K>,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        self.state.update(item.value, item.count);
        Ok(self
            .state
            .compute_update(FormatOptions::new(self.name()).precision(4)))
    }

    fn compute(&mut self) -> Result<SerializedEntry, TensorReadError> {
        Ok(self
            .state
            .compute_final(FormatOptions::new(self.name()).precision(4)))
    }

    fn clear(&mut self) {
        self.state.reset()
    }
}

impl<K: Quantity> Numeric for MeanMetric<K> {
    fn value(&self) -> Option<NumericEntry> {
        Some(self.state.current_value())
    }

    fn running_value(&self) -> Option<NumericEntry> {
        Some(self.state.running_value())
    }

    fn final_value(&self) -> NumericEntry {
        self.state.final_value()
    }
}

macro_rules! quantity {
    ($(#[$doc:meta])* $ty:ident, $name:literal, $higher:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy)]
        pub struct $ty;
        impl Quantity for $ty {
            const NAME: &'static str = $name;
            const HIGHER_IS_BETTER: bool = $higher;
        }
    };
}

quantity!(/// Weighted total loss.
    Loss, "loss", false);
quantity!(/// L_c, classification.
    LossClass, "l_c", false);
quantity!(/// L_t, translation.
    LossTrans, "l_t", false);
quantity!(/// L_r, rotation.
    LossRot, "l_r", false);
quantity!(/// L_s, shape.
    LossShape, "l_s", false);
quantity!(/// L_sym, symmetry.
    LossSym, "l_sym", false);
quantity!(/// L_rank, listwise selection.
    LossRank, "l_rank", false);
quantity!(/// L_R, rotation matrices.
    LossRotMat, "l_rmat", false);
quantity!(/// Validation match accuracy.
    ValMa, "val_ma", true);
quantity!(/// Validation shape Chamfer distance.
    ValScd, "val_scd", false);
quantity!(/// Validation part accuracy.
    ValPa, "val_pa", true);
quantity!(/// Validation connectivity accuracy.
    ValCa, "val_ca", true);
quantity!(/// What the best checkpoint is chosen by: the mean of validation MA and PA (PA alone
    /// when the parts are known and MA is not measured). MA alone saturates (0.99 of 300
    /// samples from epoch 52 of the chair preset's 75, while PA still rose from 0.77 to 0.84),
    /// and burn-train keeps the earliest of equal values.
    ValSelect, "val_select", true);

macro_rules! loss_adaptor {
    ($ty:ident, $field:ident) => {
        impl Adaptor<Mean<$ty>> for TrainStepOutput {
            fn adapt(&self) -> Mean<$ty> {
                Mean::new(self.terms.$field, self.assemblies)
            }
        }
    };
}

loss_adaptor!(Loss, total);
loss_adaptor!(LossClass, classification);
loss_adaptor!(LossTrans, translation);
loss_adaptor!(LossRot, rotation);
loss_adaptor!(LossShape, shape);
loss_adaptor!(LossSym, symmetry);
loss_adaptor!(LossRank, ranking);
loss_adaptor!(LossRotMat, rotation_matrix);

fn sample_mean<K>(values: impl Iterator<Item = f64>) -> Mean<K> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    Mean::new(if n == 0 { 0.0 } else { sum / n as f64 }, n)
}

macro_rules! val_adaptor {
    ($ty:ident, |$m:ident| $value:expr) => {
        impl Adaptor<Mean<$ty>> for ValStepOutput {
            fn adapt(&self) -> Mean<$ty> {
                sample_mean(self.metrics.iter().filter_map(|$m| $value))
            }
        }
    };
}

val_adaptor!(ValMa, |m| Some(m.ma));
val_adaptor!(ValScd, |m| Some(m.scd));
val_adaptor!(ValPa, |m| Some(m.pa));
// CA only over the samples that have contact pairs.
val_adaptor!(ValCa, |m| m.ca);
val_adaptor!(ValSelect, |m| Some(selection_score(m.ma, m.pa)));

/// Validation PA by the semantic class of the missing part (k = 1 samples; the paper's Fig.
/// 3(b)): not a number but a list, carried to the run log as text, `CLASS:SUM:COUNT` per
/// class (the PA summed over the class's samples, and their count) joined by `;`.
#[derive(Clone, Default)]
pub struct ClassPa {
    sums: std::collections::BTreeMap<i64, (f64, usize)>,
}

/// `ClassPa`'s name in burn-train's logs.
pub const CLASS_PA: &str = "val_pa_by_class";

/// One validation step's `(class, PA)` of its k = 1 samples.
pub struct ClassPaBatch(pub Vec<(i64, f64)>);

impl Adaptor<ClassPaBatch> for ValStepOutput {
    fn adapt(&self) -> ClassPaBatch {
        ClassPaBatch(
            self.classes
                .iter()
                .zip(&self.metrics)
                .filter_map(|(c, m)| Some(((*c)?, m.pa)))
                .collect(),
        )
    }
}

impl ClassPa {
    fn entry(&self) -> SerializedEntry {
        let serialized = self
            .sums
            .iter()
            .map(|(c, (sum, n))| format!("{c}:{sum}:{n}"))
            .collect::<Vec<_>>()
            .join(";");
        let formatted = self
            .sums
            .iter()
            .map(|(c, (sum, n))| format!("{c} {:.3}", sum / *n as f64))
            .collect::<Vec<_>>()
            .join(", ");
        SerializedEntry {
            formatted,
            serialized,
        }
    }
}

/// Reads [`ClassPa`]'s text back: `(class, mean PA, samples)` in class order; a malformed
/// entry is left out.
pub fn parse_class_pa(text: &str) -> Vec<(i64, f64, usize)> {
    text.split(';')
        .filter_map(|e| {
            let mut f = e.split(':');
            let (c, sum, n) = (
                f.next()?.parse().ok()?,
                f.next()?.parse::<f64>().ok()?,
                f.next()?.parse::<usize>().ok()?,
            );
            (n > 0).then(|| (c, sum / n as f64, n))
        })
        .collect()
}

impl Metric for ClassPa {
    type Input = ClassPaBatch;

    fn name(&self) -> MetricName {
        Arc::new(CLASS_PA.to_string())
    }

    fn attributes(&self) -> MetricAttributes {
        MetricAttributes::None
    }

    fn update(
        &mut self,
        item: &ClassPaBatch,
        _metadata: &MetricMetadata,
    ) -> Result<SerializedEntry, TensorReadError> {
        for &(c, pa) in &item.0 {
            let e = self.sums.entry(c).or_default();
            e.0 += pa;
            e.1 += 1;
        }
        Ok(self.entry())
    }

    fn compute(&mut self) -> Result<SerializedEntry, TensorReadError> {
        Ok(self.entry())
    }

    fn clear(&mut self) {
        self.sums.clear()
    }
}

/// [`ValSelect`] of one sample, or of an epoch's means (it is linear in both).
pub(crate) fn selection_score(ma: f64, pa: f64) -> f64 {
    if ma.is_finite() { 0.5 * (ma + pa) } else { pa }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::metrics::SampleMetrics;
    use burn::data::dataloader::Progress;

    fn meta() -> MetricMetadata {
        MetricMetadata {
            progress: Progress::new(1, 1, None),
            iteration: Some(1),
            lr: None,
        }
    }

    #[test]
    fn epoch_value_is_the_per_sample_mean_over_unequal_batches() {
        let m = |ma: f64, ca: Option<f64>| SampleMetrics {
            ma,
            scd: 0.0,
            scd_l1: 0.0,
            scd_added: 0.0,
            pa: 0.0,
            ca,
        };
        let batches = [
            ValStepOutput {
                metrics: vec![m(1.0, Some(1.0)), m(1.0, None), m(0.0, Some(0.0))],
                classes: vec![None; 3],
            },
            ValStepOutput {
                metrics: vec![m(0.0, None)],
                classes: vec![None],
            },
        ];
        let mut ma = MeanMetric::<ValMa>::default();
        let mut ca = MeanMetric::<ValCa>::default();
        for b in &batches {
            ma.update(&b.adapt(), &meta()).unwrap();
            ca.update(&b.adapt(), &meta()).unwrap();
        }
        // MA: 2 of 4 samples (a mean of batch means would give (2/3 + 0) / 2 = 1/3).
        assert!((ma.final_value().current() - 0.5).abs() < 1e-12);
        // CA: only the two samples with contacts count.
        assert!((ca.final_value().current() - 0.5).abs() < 1e-12);
    }

    /// PA by class over two steps, by hand: class 3 has PA 1, 0 and 1 (mean 2/3), class 0 one
    /// sample of PA 1; a sample without a class (k > 1) counts nowhere.
    #[test]
    fn pa_by_class_is_the_mean_over_each_class_samples() {
        let m = |pa: f64| SampleMetrics {
            ma: 1.0,
            scd: 0.0,
            scd_l1: 0.0,
            scd_added: 0.0,
            pa,
            ca: None,
        };
        let batches = [
            ValStepOutput {
                metrics: vec![m(1.0), m(0.0), m(0.0)],
                classes: vec![Some(3), Some(3), None],
            },
            ValStepOutput {
                metrics: vec![m(1.0), m(1.0)],
                classes: vec![Some(0), Some(3)],
            },
        ];
        let mut metric = ClassPa::default();
        for b in &batches {
            metric.update(&b.adapt(), &meta()).unwrap();
        }
        let got = parse_class_pa(&metric.compute().unwrap().serialized);
        assert_eq!(got.len(), 2);
        assert_eq!((got[0].0, got[0].1, got[0].2), (0, 1.0, 1));
        assert_eq!((got[1].0, got[1].2), (3, 3));
        assert!((got[1].1 - 2.0 / 3.0).abs() < 1e-12);
        metric.clear();
        assert!(parse_class_pa(&metric.compute().unwrap().serialized).is_empty());
    }
}
