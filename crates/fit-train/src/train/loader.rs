//! Burn data loaders over prepared assemblies: the training loader draws, per batch, the
//! missing parts and the training toolkit (paper, "Implementation Details"); the validation
//! loader serves fixed k = 1 samples with the original toolkit.
//!
//! Items are host data only (no tensors), so one loader serves every device: the step uploads
//! its batch to the device its model copy lives on.
//!
//! Determinism: epoch e's shuffle and batch b's samples are seeded by `(seed, e[, b])`. The
//! training loader counts the epochs it has served, starting after the epoch a run resumes
//! from, so a resumed run sees exactly the batches the uninterrupted run would have seen.
//!
//! Data parallelism: burn-train splits the training loader into one slice per device. A slice
//! here is a share of *every* batch (the first device takes the first half of each batch's
//! samples, and so on), so n devices train on the same global batches as one device; each
//! shard carries the weight `shard / batch` that makes the summed gradients the batch mean.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use burn::data::dataloader::{DataLoader, DataLoaderIterator, Progress};
use burn::data::dataset::DatasetError;
use burn::prelude::Device;
use burn::train::Interrupter;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use fit_data::augment::{Augment, apply_to_samples};
use fit_data::batch::Batch;
use fit_data::frame::{Frame, in_frame};
use fit_data::prepare::stable_hash;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::{Sample, TrainingDraw, training_samples_with};

/// What the training loader needs besides the shapes.
#[derive(Debug, Clone)]
pub struct TrainPlan {
    /// Assemblies per (global) batch.
    pub batch_size: usize,
    /// How each assembly's missing parts and training toolkit are drawn.
    pub draw: TrainingDraw,
    /// Seed of shuffling, sampling and dropout.
    pub seed: u64,
    /// The model's part-aware class scope (`model.class_scope`).
    pub classes: fit_data::batch::ClassScope,
    /// The frame the samples are shown in (`train.frame`).
    pub frame: Frame,
    /// What is applied to each training sample (`train.augment`), after the frame.
    pub augment: Augment,
}

/// One training step's input: a collated batch (or this device's share of it).
pub struct TrainItem {
    /// The batch; `None` when this device's share of a small last batch is empty.
    pub batch: Option<Batch>,
    /// 1-based epoch.
    pub epoch: usize,
    /// 0-based batch index within the epoch.
    pub index: usize,
    /// This share's fraction of the global batch (1 on a single device).
    pub weight: f32,
    /// Seed of this step's dropout.
    pub dropout_seed: u64,
    /// Lets the step stop the run (non-finite loss).
    pub interrupter: Interrupter,
}

/// The training loader (see the module docs).
pub struct TrainLoader {
    shapes: Arc<Vec<PreparedShape>>,
    plan: TrainPlan,
    /// Share of each batch, as fractions of the dataset length (`[0, n)` for the whole batch).
    share: (usize, usize),
    /// The next epoch to serve, shared by all slices of one loader.
    next_epoch: Arc<AtomicUsize>,
    interrupter: Interrupter,
}

impl TrainLoader {
    /// A loader whose first epoch is `first_epoch` (1 for a fresh run, E + 1 when resuming
    /// after epoch E).
    pub fn new(
        shapes: Arc<Vec<PreparedShape>>,
        plan: TrainPlan,
        first_epoch: usize,
        interrupter: Interrupter,
    ) -> Self {
        let n = shapes.len();
        TrainLoader {
            shapes,
            plan,
            share: (0, n),
            next_epoch: Arc::new(AtomicUsize::new(first_epoch)),
            interrupter,
        }
    }

    /// Batches per epoch.
    pub fn steps(&self) -> usize {
        self.shapes.len().div_ceil(self.plan.batch_size.max(1))
    }

    fn with_share(&self, share: (usize, usize)) -> Self {
        TrainLoader {
            shapes: self.shapes.clone(),
            plan: self.plan.clone(),
            share,
            next_epoch: self.next_epoch.clone(),
            interrupter: self.interrupter.clone(),
        }
    }

    /// The `[lo, hi)` range of a batch of `len` samples that this share takes.
    fn bounds(&self, len: usize) -> (usize, usize) {
        let n = self.shapes.len().max(1);
        (len * self.share.0 / n, len * self.share.1 / n)
    }
}

/// `hash(tag, seed, epoch, batch)`, the seeds of one epoch's randomness.
pub(crate) fn step_seed(tag: &[u8], seed: u64, epoch: usize, batch: usize) -> u64 {
    stable_hash(&[
        tag,
        &seed.to_le_bytes(),
        &(epoch as u64).to_le_bytes(),
        &(batch as u64).to_le_bytes(),
    ])
}

/// The shuffled batches of shape indices for one epoch.
pub(crate) fn epoch_batches(
    shapes: usize,
    batch_size: usize,
    seed: u64,
    epoch: usize,
) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..shapes).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(step_seed(
        b"shuffle", seed, epoch, 0,
    )));
    order
        .chunks(batch_size.max(1))
        .map(<[usize]>::to_vec)
        .collect()
}

/// The samples (missing parts and training toolkit) of one batch.
pub fn batch_samples(
    shapes: &[PreparedShape],
    plan: &TrainPlan,
    epoch: usize,
    index: usize,
    chunk: &[usize],
) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(step_seed(b"batch", plan.seed, epoch, index));
    training_samples_with(shapes, chunk, &plan.draw, &mut rng)
}

struct TrainIter<'a> {
    loader: &'a TrainLoader,
    epoch: usize,
    batches: std::vec::IntoIter<Vec<usize>>,
    index: usize,
    done: usize,
    total: usize,
}

impl Iterator for TrainIter<'_> {
    type Item = Result<TrainItem, DatasetError>;

    fn next(&mut self) -> Option<Self::Item> {
        let chunk = self.batches.next()?;
        let l = self.loader;
        let samples = batch_samples(&l.shapes, &l.plan, self.epoch, self.index, &chunk);
        let (lo, hi) = l.bounds(samples.len());
        self.done += hi - lo;
        // Drawn for the whole batch, so every device's share sees the transforms one device
        // would.
        let transforms = (!l.plan.augment.is_off()).then(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(step_seed(
                b"augment",
                l.plan.seed,
                self.epoch,
                self.index,
            ));
            (0..samples.len())
                .map(|_| l.plan.augment.draw(&mut rng))
                .collect::<Vec<_>>()
        });
        let collate = || {
            let mine = &samples[lo..hi];
            // In the given frame each sample's shapes are re-normalised by its given parts
            // (targets included, so the loss is taken in the frame the model sees).
            let framed = (l.plan.frame != Frame::Shape).then(|| {
                let (local, moved, _) = in_frame(&l.shapes, mine, l.plan.frame);
                (local, moved)
            });
            let (shapes, mine) = match &framed {
                Some((local, moved)) => (local.as_slice(), moved.as_slice()),
                None => (l.shapes.as_slice(), mine),
            };
            match &transforms {
                None => Batch::collate_with(shapes, mine, l.plan.classes),
                Some(tf) => {
                    let (aug, moved) = apply_to_samples(shapes, mine, &tf[lo..hi]);
                    Batch::collate_with(&aug, &moved, l.plan.classes)
                }
            }
        };
        let item = TrainItem {
            batch: (hi > lo).then(collate),
            epoch: self.epoch,
            index: self.index,
            weight: (hi - lo) as f32 / samples.len().max(1) as f32,
            dropout_seed: step_seed(b"dropout", l.plan.seed, self.epoch, self.index) ^ lo as u64,
            interrupter: l.interrupter.clone(),
        };
        self.index += 1;
        Some(Ok(item))
    }
}

impl DataLoaderIterator<TrainItem> for TrainIter<'_> {
    fn progress(&self) -> Progress {
        Progress::new(self.done, self.total, Some("assemblies".into()))
    }
}

impl DataLoader<TrainItem> for TrainLoader {
    fn iter<'a>(&'a self) -> Box<dyn DataLoaderIterator<TrainItem> + 'a> {
        // Every slice of one loader is iterated once per epoch; the first slice of a split
        // loader (or the only one) advances the shared counter.
        let epoch = if self.share.0 == 0 {
            self.next_epoch.fetch_add(1, Ordering::SeqCst)
        } else {
            self.next_epoch.load(Ordering::SeqCst) - 1
        };
        let batches = epoch_batches(
            self.shapes.len(),
            self.plan.batch_size,
            self.plan.seed,
            epoch,
        );
        let total = batches
            .iter()
            .map(|b| self.bounds(b.len()))
            .map(|(lo, hi)| hi - lo)
            .sum();
        Box::new(TrainIter {
            loader: self,
            epoch,
            batches: batches.into_iter(),
            index: 0,
            done: 0,
            total,
        })
    }

    fn num_items(&self) -> usize {
        self.shapes.len()
    }

    fn to_device(&self, _device: &Device) -> Arc<dyn DataLoader<TrainItem>> {
        Arc::new(self.with_share(self.share))
    }

    fn slice(&self, start: usize, end: usize) -> Arc<dyn DataLoader<TrainItem>> {
        Arc::new(self.with_share((start, end)))
    }
}

/// One validation step's input: samples of the validation split.
#[derive(Debug, Clone)]
pub struct ValItem {
    /// The validation shapes.
    pub shapes: Arc<Vec<PreparedShape>>,
    /// The samples of this step.
    pub samples: Vec<Sample>,
}

/// The validation loader: fixed samples in fixed chunks.
pub struct ValLoader {
    shapes: Arc<Vec<PreparedShape>>,
    samples: Arc<Vec<Sample>>,
    range: (usize, usize),
    batch_size: usize,
}

impl ValLoader {
    /// Serves `samples` in chunks of `batch_size`.
    pub fn new(shapes: Arc<Vec<PreparedShape>>, samples: Vec<Sample>, batch_size: usize) -> Self {
        let n = samples.len();
        ValLoader {
            shapes,
            samples: Arc::new(samples),
            range: (0, n),
            batch_size: batch_size.max(1),
        }
    }
}

struct ValIter<'a> {
    loader: &'a ValLoader,
    at: usize,
}

impl Iterator for ValIter<'_> {
    type Item = Result<ValItem, DatasetError>;

    fn next(&mut self) -> Option<Self::Item> {
        let l = self.loader;
        if self.at >= l.range.1 {
            return None;
        }
        let end = (self.at + l.batch_size).min(l.range.1);
        let item = ValItem {
            shapes: l.shapes.clone(),
            samples: l.samples[self.at..end].to_vec(),
        };
        self.at = end;
        Some(Ok(item))
    }
}

impl DataLoaderIterator<ValItem> for ValIter<'_> {
    fn progress(&self) -> Progress {
        Progress::new(
            self.at - self.loader.range.0,
            self.loader.range.1 - self.loader.range.0,
            Some("samples".into()),
        )
    }
}

impl DataLoader<ValItem> for ValLoader {
    fn iter<'a>(&'a self) -> Box<dyn DataLoaderIterator<ValItem> + 'a> {
        Box::new(ValIter {
            loader: self,
            at: self.range.0,
        })
    }

    fn num_items(&self) -> usize {
        self.range.1 - self.range.0
    }

    fn to_device(&self, _device: &Device) -> Arc<dyn DataLoader<ValItem>> {
        Arc::new(ValLoader {
            shapes: self.shapes.clone(),
            samples: self.samples.clone(),
            range: self.range,
            batch_size: self.batch_size,
        })
    }

    fn slice(&self, start: usize, end: usize) -> Arc<dyn DataLoader<ValItem>> {
        let (a, b) = (self.range.0 + start, (self.range.0 + end).min(self.range.1));
        Arc::new(ValLoader {
            shapes: self.shapes.clone(),
            samples: self.samples.clone(),
            range: (a, b.max(a)),
            batch_size: self.batch_size,
        })
    }
}
