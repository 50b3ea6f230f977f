//! Missing-part combinations and toolkits (paper, "Toolkit Construction" and "Implementation
//! Details").
//!
//! - **Original toolkit** (M = 10): the k missing parts plus `m1 = 10 − k` parts sampled from
//!   the same assembly.
//! - **Blended toolkit** (M = 30): the k missing parts, `m1 = 10 − k` from the same assembly and
//!   `m2 = 20` from the negative assembly, the previous one of the split taken as a circular
//!   queue.
//! - **Box toolkit** (M ≤ 10, not in the paper): the k missing parts and up to `10 − k`
//!   distinct parts of the negative assembly (each drawn once: fewer when it has fewer), none of
//!   the assembly's own. A user's box of loose parts holds no copy of a part already assembled
//!   and each loose part once, unlike both of the paper's toolkits, whose `m1` own parts are
//!   copies of given parts (so a copy of a given leg is a right answer for a missing leg) and
//!   whose draws repeat parts when a pool is smaller than asked (so the right part is often the
//!   one candidate that appears once).
//! - **Training toolkit** (M = 30): `m1 = 10 − k` from the assembly and `m2 = 20` from the other
//!   assemblies of the same batch.
//!
//! Choices where the paper is silent:
//! - "Sampled from the same assembly" draws from its *given* parts (the assembly minus the
//!   missing parts), as from a duplicate of the toy: each missing part is in the toolkit once.
//! - Class-balanced sampling: items are grouped by class (geometric-equivalence class within a
//!   shape, `(shape, class)` across shapes), then drawn round-robin — each round visits the
//!   classes in a fresh random order and takes one unused item of each — so a major class
//!   (legs) cannot crowd out the others.
//! - When a pool has fewer items than asked, the draw continues with replacement (the same
//!   round-robin over all items again), so a toolkit always has its full size; an empty pool
//!   (e.g. a batch of one shape) contributes nothing.
//! - A candidate is *correct* when it comes from the same shape and has the same geometric
//!   class as one of the missing parts; candidates from other shapes never are.

use std::collections::{BTreeMap, HashSet};

use rand::seq::SliceRandom;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::prepared::PreparedShape;

/// At most this many missing-part combinations per assembly when k > 2.
pub const MAX_COMBINATIONS: usize = 500;
/// Candidates of the original toolkit.
pub const ORIGINAL_SIZE: usize = 10;
/// Parts from the negative assembly (blended) or the other batch shapes (training).
pub const NEGATIVES: usize = 20;

/// A candidate part of a toolkit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Candidate {
    /// Index of the source shape in the dataset.
    pub shape: usize,
    /// Part index within that shape.
    pub part: usize,
    /// Same shape and same geometric class as a missing part.
    pub correct: bool,
}

/// One sample: an incomplete assembly and its toolkit.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Index of the assembly in the dataset.
    pub shape: usize,
    /// Indices of its missing parts (sorted).
    pub missing: Vec<usize>,
    /// Shuffled candidates.
    pub toolkit: Vec<Candidate>,
}

impl Sample {
    /// Indices of the given (not missing) parts.
    pub fn given(&self, num_parts: usize) -> Vec<usize> {
        (0..num_parts)
            .filter(|i| !self.missing.contains(i))
            .collect()
    }
}

/// The toolkit kinds used at evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ToolkitKind {
    /// M = 10, all from the assembly itself.
    Original,
    /// M = 30, 20 of them from the negative assembly.
    Blended,
    /// M ≤ 10: the missing parts and up to `10 − k` distinct parts of the negative assembly, no
    /// copies of given parts and no part twice (a user's box; see the module docs).
    Box,
}

impl ToolkitKind {
    /// `original` or `blended`.
    pub fn name(self) -> &'static str {
        match self {
            ToolkitKind::Original => "original",
            ToolkitKind::Blended => "blended",
            ToolkitKind::Box => "box",
        }
    }
}

impl std::str::FromStr for ToolkitKind {
    type Err = crate::DataError;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "original" => Ok(ToolkitKind::Original),
            "blended" => Ok(ToolkitKind::Blended),
            "box" => Ok(ToolkitKind::Box),
            _ => Err(crate::DataError::Invalid(format!(
                "unknown toolkit '{s}' (expected original, blended or box)"
            ))),
        }
    }
}

/// Binomial coefficient C(n, k), saturating.
pub fn binomial(n: usize, k: usize) -> u128 {
    if k > n {
        return 0;
    }
    let k = k.min(n - k);
    (0..k).fold(1u128, |acc, i| {
        acc.saturating_mul((n - i) as u128) / (i as u128 + 1)
    })
}

/// The combinations of `k` missing parts of an `n`-part assembly: all of them when `k ≤ 2` or
/// when there are at most `cap`, else `cap` distinct ones drawn uniformly (seeded). Sorted
/// lexicographically. Empty unless `0 < k < n` (an assembly needs a given part).
pub fn missing_combinations(n: usize, k: usize, cap: usize, rng: &mut impl Rng) -> Vec<Vec<usize>> {
    if k == 0 || k >= n {
        return Vec::new();
    }
    let total = binomial(n, k);
    if k <= 2 || total <= cap as u128 {
        let mut out = Vec::new();
        let mut c: Vec<usize> = (0..k).collect();
        loop {
            out.push(c.clone());
            // Next combination in lexicographic order.
            let Some(i) = (0..k).rev().find(|&i| c[i] < n - k + i) else {
                break;
            };
            c[i] += 1;
            for j in i + 1..k {
                c[j] = c[j - 1] + 1;
            }
        }
        return out;
    }
    let mut seen = HashSet::new();
    let mut all: Vec<usize> = (0..n).collect();
    while seen.len() < cap {
        all.shuffle(rng);
        let mut c = all[..k].to_vec();
        c.sort_unstable();
        seen.insert(c);
    }
    let mut out: Vec<Vec<usize>> = seen.into_iter().collect();
    out.sort();
    out
}

/// Class-balanced draw of `count` items (see the module documentation).
pub fn balanced_sample<K: Ord + Clone, T: Copy>(
    pool: &[(K, T)],
    count: usize,
    rng: &mut impl Rng,
) -> Vec<T> {
    balanced_sample_with(pool, count, true, rng)
}

/// [`balanced_sample`], or with `repeat = false` one pass only: each item at most once, so
/// fewer than `count` items when the pool is smaller (as a real box holds each part once).
pub fn balanced_sample_with<K: Ord + Clone, T: Copy>(
    pool: &[(K, T)],
    count: usize,
    repeat: bool,
    rng: &mut impl Rng,
) -> Vec<T> {
    if pool.is_empty() {
        return Vec::new();
    }
    let count = if repeat { count } else { count.min(pool.len()) };
    let mut classes: BTreeMap<K, Vec<T>> = BTreeMap::new();
    for (k, t) in pool {
        classes.entry(k.clone()).or_default().push(*t);
    }
    let mut groups: Vec<Vec<T>> = classes.into_values().collect();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        // One pass over the pool without replacement, then again (with replacement overall).
        groups.iter_mut().for_each(|g| g.shuffle(rng));
        let mut next = vec![0usize; groups.len()];
        let mut remaining: usize = groups.iter().map(Vec::len).sum();
        while remaining > 0 && out.len() < count {
            let mut order: Vec<usize> = (0..groups.len())
                .filter(|&g| next[g] < groups[g].len())
                .collect();
            order.shuffle(rng);
            for g in order {
                if out.len() == count {
                    break;
                }
                out.push(groups[g][next[g]]);
                next[g] += 1;
                remaining -= 1;
            }
        }
    }
    out
}

/// Builds a toolkit for `shape` missing `missing`: the missing parts, `m1` parts drawn from the
/// shape's given parts and `m2` drawn from the shapes `others`, all class-balanced, shuffled.
pub fn build_toolkit(
    shapes: &[PreparedShape],
    shape: usize,
    missing: &[usize],
    m1: usize,
    others: &[usize],
    m2: usize,
    rng: &mut impl Rng,
) -> Vec<Candidate> {
    build_toolkit_with(shapes, shape, missing, others, (m1, m2), true, rng)
}

/// [`build_toolkit`] with `counts = (m1, m2)`; with `repeat = false` no part is drawn twice
/// (each pool gives at most its size: a smaller toolkit), as a real box holds each part once.
/// The paper's draw repeats parts when a pool is smaller than asked, and the right part is
/// then the one candidate that appears once, a cue no real box offers.
pub fn build_toolkit_with(
    shapes: &[PreparedShape],
    shape: usize,
    missing: &[usize],
    others: &[usize],
    counts: (usize, usize),
    repeat: bool,
    rng: &mut impl Rng,
) -> Vec<Candidate> {
    let (m1, m2) = counts;
    let s = &shapes[shape];
    let missing_classes: Vec<i64> = missing.iter().map(|&i| s.geo_part_ids[i]).collect();
    let correct = |src: usize, part: usize| {
        src == shape && missing_classes.contains(&shapes[src].geo_part_ids[part])
    };
    let mut out: Vec<Candidate> = missing
        .iter()
        .map(|&p| Candidate {
            shape,
            part: p,
            correct: true,
        })
        .collect();
    let own: Vec<(i64, usize)> = (0..s.num_parts())
        .filter(|i| !missing.contains(i))
        .map(|i| (s.geo_part_ids[i], i))
        .collect();
    out.extend(
        balanced_sample_with(&own, m1, repeat, rng)
            .into_iter()
            .map(|p| Candidate {
                shape,
                part: p,
                correct: correct(shape, p),
            }),
    );
    let pool: Vec<((usize, i64), (usize, usize))> = others
        .iter()
        .flat_map(|&o| {
            (0..shapes[o].num_parts()).map(move |p| ((o, shapes[o].geo_part_ids[p]), (o, p)))
        })
        .collect();
    out.extend(
        balanced_sample_with(&pool, m2, repeat, rng)
            .into_iter()
            .map(|(o, p)| Candidate {
                shape: o,
                part: p,
                correct: correct(o, p),
            }),
    );
    out.shuffle(rng);
    out
}

/// The negative assembly of `shape`: the previous one in the split, circularly.
pub fn negative_of(shape: usize, count: usize) -> usize {
    (shape + count - 1) % count
}

/// Every evaluation sample of a split for `k` missing parts and a toolkit kind: each shape with
/// more than `k` parts, each of its missing-part combinations (≤ 500 when k > 2), each with a
/// toolkit drawn from a generator seeded by `(seed, shape, combination)`.
pub fn eval_samples(
    shapes: &[PreparedShape],
    k: usize,
    kind: ToolkitKind,
    seed: u64,
) -> Vec<Sample> {
    let mut out = Vec::new();
    for (si, s) in shapes.iter().enumerate() {
        let h = |tag: &[u8], c: usize| {
            crate::prepare::stable_hash(&[
                tag,
                &seed.to_le_bytes(),
                &(si as u64).to_le_bytes(),
                &(k as u64).to_le_bytes(),
                &(c as u64).to_le_bytes(),
            ])
        };
        let combos = missing_combinations(
            s.num_parts(),
            k,
            MAX_COMBINATIONS,
            &mut ChaCha8Rng::seed_from_u64(h(b"combos", 0)),
        );
        for (ci, missing) in combos.into_iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(h(kind.name().as_bytes(), ci));
            let m1 = ORIGINAL_SIZE.saturating_sub(k);
            let toolkit = match kind {
                ToolkitKind::Original => build_toolkit(shapes, si, &missing, m1, &[], 0, &mut rng),
                ToolkitKind::Blended => build_toolkit(
                    shapes,
                    si,
                    &missing,
                    m1,
                    &[negative_of(si, shapes.len())],
                    NEGATIVES,
                    &mut rng,
                ),
                ToolkitKind::Box => build_toolkit_with(
                    shapes,
                    si,
                    &missing,
                    &[negative_of(si, shapes.len())],
                    (0, m1),
                    false,
                    &mut rng,
                ),
            };
            out.push(Sample {
                shape: si,
                missing,
                toolkit,
            });
        }
    }
    out
}

/// How the missing parts of a training assembly are drawn (`train.missing`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingDraw {
    /// A uniformly random k-subset of the parts (the paper; the evaluation's distribution,
    /// which takes every part or combination in turn).
    #[default]
    Parts,
    /// Class-balanced: k times, a geometric class drawn uniformly among the classes with
    /// parts left, then one of its parts. A unique part (a seat, a back) is then missing as
    /// often as a whole group of identical legs, instead of once per four legs.
    Classes,
    /// Each sample drawn one way or the other with probability ½: unique parts missing about
    /// twice as often as with `Parts`, half as often as with `Classes`.
    Mixed,
}

/// Where the training toolkit's `m2` foreign parts come from (`train.negative_source`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NegativeSource {
    /// The other assemblies of the batch, pooled (the paper's training toolkit). With 7 other
    /// chairs and 20 draws, class-balanced, almost every foreign part is alone in its class.
    #[default]
    Batch,
    /// One other assembly of the batch, drawn per sample, as the blended test toolkit takes
    /// its 20 parts from one negative assembly: foreign parts then come in classes of two or
    /// three copies, as they do at test time (96 % of them in the blended toolkit).
    OneShape,
}

/// How one batch's training samples are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrainingDraw {
    /// k is drawn uniformly from `1..=k_max` (and below the shape's part count).
    pub k_max: usize,
    /// `m2`, the foreign parts of the toolkit.
    pub negatives: usize,
    /// How the missing parts are drawn.
    pub missing: MissingDraw,
    /// Where the foreign parts come from.
    pub source: NegativeSource,
    /// The share of samples whose toolkit has no foreign parts (the original test toolkit's
    /// form, `10 − k` own parts); 0 in the paper, where every training toolkit has 30.
    pub no_negatives_share: f64,
    /// The share of training samples whose toolkit has no copies of given parts (`m1 = 0`:
    /// the box toolkit's form, a user's box of loose parts); 0 in the paper. Drawn among the
    /// samples that keep their foreign parts.
    pub no_copies_share: f64,
    /// Draw no part twice: each pool (the given parts, the other assemblies' parts) gives at
    /// most its size, so toolkits are smaller when pools are (false in the paper).
    pub distinct: bool,
}

impl TrainingDraw {
    /// The paper's draw: a uniform k-subset missing, foreign parts pooled over the batch.
    pub fn paper(k_max: usize, negatives: usize) -> Self {
        TrainingDraw {
            k_max,
            negatives,
            missing: MissingDraw::Parts,
            source: NegativeSource::Batch,
            no_negatives_share: 0.0,
            no_copies_share: 0.0,
            distinct: false,
        }
    }
}

/// `k` distinct parts of `shape`, drawn as `draw` says.
fn draw_missing(
    shape: &PreparedShape,
    k: usize,
    draw: MissingDraw,
    rng: &mut impl Rng,
) -> Vec<usize> {
    let n = shape.num_parts();
    let by_class = match draw {
        MissingDraw::Parts => false,
        MissingDraw::Classes => true,
        MissingDraw::Mixed => rng.random_bool(0.5),
    };
    let mut missing = if !by_class {
        let mut idx: Vec<usize> = (0..n).collect();
        idx.shuffle(rng);
        idx[..k.min(n)].to_vec()
    } else {
        let mut classes: BTreeMap<i64, Vec<usize>> = BTreeMap::new();
        for (i, &g) in shape.geo_part_ids.iter().enumerate().take(n) {
            classes.entry(g).or_default().push(i);
        }
        let mut pools: Vec<Vec<usize>> = classes.into_values().collect();
        let mut out = Vec::with_capacity(k);
        while out.len() < k.min(n) {
            pools.retain(|p| !p.is_empty());
            let c = rng.random_range(0..pools.len());
            let j = rng.random_range(0..pools[c].len());
            out.push(pools[c].swap_remove(j));
        }
        out
    };
    missing.sort_unstable();
    missing
}

/// Training samples for one batch of shape indices: for each shape, k drawn uniformly from
/// `1..=k_max` (and below its part count), a random k-subset missing, and a training toolkit
/// (`m1 = 10 − k` own parts, `m2 = negatives` from the other shapes of the batch; the paper
/// uses [`NEGATIVES`] = 20).
pub fn training_samples(
    shapes: &[PreparedShape],
    batch: &[usize],
    k_max: usize,
    negatives: usize,
    rng: &mut impl Rng,
) -> Vec<Sample> {
    training_samples_with(shapes, batch, &TrainingDraw::paper(k_max, negatives), rng)
}

/// [`training_samples`] drawn as `draw` says.
pub fn training_samples_with(
    shapes: &[PreparedShape],
    batch: &[usize],
    draw: &TrainingDraw,
    rng: &mut impl Rng,
) -> Vec<Sample> {
    let (k_max, negatives) = (draw.k_max, draw.negatives);
    batch
        .iter()
        .map(|&si| {
            let n = shapes[si].num_parts();
            let k = rng.random_range(1..=k_max.clamp(1, n.saturating_sub(1).max(1)));
            let missing = draw_missing(&shapes[si], k, draw.missing, rng);
            let mut others: Vec<usize> = batch.iter().copied().filter(|&o| o != si).collect();
            if draw.source == NegativeSource::OneShape && !others.is_empty() {
                others = vec![others[rng.random_range(0..others.len())]];
            }
            // Drawn only when asked for, so that the paper's draw keeps its random stream.
            let negatives = if draw.no_negatives_share > 0.0
                && rng.random_bool(draw.no_negatives_share.min(1.0))
            {
                0
            } else {
                negatives
            };
            // Only for samples that keep foreign parts (a toolkit of the missing parts alone
            // would give the answer away); drawn only when asked for, as above.
            let own = if negatives > 0
                && draw.no_copies_share > 0.0
                && rng.random_bool(draw.no_copies_share.min(1.0))
            {
                0
            } else {
                ORIGINAL_SIZE.saturating_sub(k)
            };
            let toolkit = build_toolkit_with(
                shapes,
                si,
                &missing,
                &others,
                (own, negatives),
                !draw.distinct,
                rng,
            );
            Sample {
                shape: si,
                missing,
                toolkit,
            }
        })
        .collect()
}
