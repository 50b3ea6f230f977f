//! Evaluation: every missing-part combination (≤ 500 per assembly when k > 2) with the original
//! and blended toolkits, scored by [`metrics`]. Submodules: [`metrics`] (MA, SCD, PA, CA per
//! sample), [`tables`] (Table 1 / 3), `references` (internal: random and oracle), [`calibration`] (the
//! `--k auto` threshold), [`pictures`] (`--render`), [`plan`] (what one `fit-eval` evaluation
//! does, validated from its options).

pub mod calibration;
pub mod metrics;
pub mod pictures;
pub mod plan;
pub(crate) mod references;
pub mod tables;

use std::collections::HashMap;

use burn::prelude::*;
use rayon::prelude::*;
use serde::Serialize;

use fit_data::frame::{Frame, in_frame, pose_to_shape_frame};
use fit_data::geometry::Pose;
use fit_data::nn::PartsIndex;
use fit_data::prepared::PreparedShape;
use fit_data::slots::{Assembly, GivenPart, Slot, SlotStatus};
use fit_data::toolkit::{Sample, ToolkitKind, eval_samples};
use fit_model::{FitInput, Model};

use crate::eval::metrics::{SampleMetrics, posed_parts_index, score_sample_indexed, select_top_k};

/// What produces scores and poses.
pub enum Predictor<'a> {
    /// A trained model on a device (no autodiff).
    Model(&'a Model, &'a Device),
    /// The random-selection reference: seeded uniform scores, identity poses at the origin.
    Random(u64),
    /// The oracle: the right parts at the ground-truth poses (`references::oracle`).
    Oracle,
}

/// Where the selected candidates are put.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// At the poses the predictor gives (the paper's).
    #[default]
    Model,
    /// A selected candidate identical to a given part goes to the free slot of the given
    /// parts' symmetry nearest its predicted pose ([`fit_data::slots`]); the others stay at
    /// their predicted poses.
    Slots,
}

impl std::str::FromStr for Placement {
    type Err = String;
    fn from_str(s: &str) -> Result<Placement, String> {
        match s {
            "model" => Ok(Placement::Model),
            "slots" => Ok(Placement::Slots),
            other => Err(format!("no placement '{other}' (model or slots)")),
        }
    }
}

/// How the candidates are ranked.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// By the predictor's scores (the paper's).
    #[default]
    Model,
    /// By the scores plus [`SLOT_BONUS`] for a candidate the given parts have a free slot for
    /// ([`fit_data::slots::SlotStatus::Free`]).
    Slots,
}

impl std::str::FromStr for Selection {
    type Err = String;
    fn from_str(s: &str) -> Result<Selection, String> {
        match s {
            "model" => Ok(Selection::Model),
            "slots" => Ok(Selection::Slots),
            other => Err(format!("no selection '{other}' (model or slots)")),
        }
    }
}

/// What `--select slots` adds to the score (a probability) of a candidate that matches a
/// given part with a free image: enough to rank it above every candidate without one unless
/// the model scores that one half a unit higher.
pub const SLOT_BONUS: f32 = 0.5;

/// The given parts of a sample at their poses in `shapes[sample.shape]`, as slots see them
/// (built once a sample for both [`select_by_slots`] and [`place_in_slots`]).
pub fn slot_assembly<'a>(shapes: &'a [PreparedShape], sample: &Sample) -> Assembly<'a> {
    let shape = &shapes[sample.shape];
    let given: Vec<GivenPart> = sample
        .given(shape.num_parts())
        .into_iter()
        .map(|i| GivenPart {
            canonical: &shape.part_pcs[i],
            pose: shape.part_poses[i],
        })
        .collect();
    Assembly::new(&given)
}

/// Adds [`SLOT_BONUS`] to the score of every candidate of `sample` that the given parts
/// (`assembly`, from [`slot_assembly`]) have a free slot for.
pub fn select_by_slots(
    assembly: &Assembly,
    shapes: &[PreparedShape],
    sample: &Sample,
    scores: &mut [f32],
) {
    for (score, c) in scores.iter_mut().zip(&sample.toolkit) {
        if assembly.status(&shapes[c.shape].part_pcs[c.part]) == SlotStatus::Free {
            *score += SLOT_BONUS;
        }
    }
}

/// Moves the `selected` candidates of one sample (best first) that are identical to a given
/// part into free slots ([`fit_data::slots`]) of the given parts (`assembly`, from
/// [`slot_assembly`]); each placed part takes its slot from the next. Returns, per selected
/// candidate, the slot it was moved to (its `source` indexes `sample.given`), or `None` where
/// its predicted pose stays.
pub fn place_in_slots(
    assembly: &Assembly,
    shapes: &[PreparedShape],
    sample: &Sample,
    selected: &[usize],
    poses: &mut [Pose],
) -> Vec<Option<Slot>> {
    let mut placed: Vec<Vec<fit_data::Point>> = Vec::new();
    selected
        .iter()
        .map(|&j| {
            let c = sample.toolkit[j];
            let cloud = &shapes[c.shape].part_pcs[c.part];
            let slot = assembly.place(cloud, &poses[j], &placed);
            if let Some(s) = &slot {
                poses[j] = s.pose;
            }
            placed.push(poses[j].apply(cloud));
            slot
        })
        .collect()
}

/// Scores and poses per sample.
pub fn predict(
    predictor: &Predictor,
    shapes: &[PreparedShape],
    samples: &[Sample],
    batch_size: usize,
) -> Vec<(Vec<f32>, Vec<Pose>)> {
    match predictor {
        Predictor::Random(seed) => crate::eval::references::random(*seed, samples),
        Predictor::Oracle => crate::eval::references::oracle(shapes, samples),
        Predictor::Model(model, device) => {
            // Batches in parallel on rayon's pool (bitwise the same results: each batch's
            // forward is independent). One forward keeps only ~1.3 of the 2 cores busy — flex
            // runs element-wise ops on the calling thread, GEMM and the k-d tree on the pool —
            // so two at a time fill the gaps.
            assembly_batches(samples, batch_size)
                .par_iter()
                .map(|chunk| predict_batch(model, device, shapes, chunk))
                .collect::<Vec<_>>()
                .into_iter()
                .flatten()
                .collect()
        }
    }
}

/// Consecutive samples cut into batches of at most `batch_size` that keep the samples of one
/// assembly together: a batch runs PointNet once per distinct cloud, and an assembly's samples
/// share their clouds (the given parts at the same poses, the same candidates), so one cut
/// through an assembly encodes its clouds twice. With `samples.chunks(32)`, k = 1 on 11-part
/// assemblies cut through 5 of every 16. Only an assembly with more samples than a batch is
/// cut (into full batches; its rest opens the next one).
fn assembly_batches(samples: &[Sample], batch_size: usize) -> Vec<&[Sample]> {
    let size = batch_size.max(1);
    let mut batches = Vec::new();
    let (mut start, mut i) = (0, 0);
    while i < samples.len() {
        let end = i + samples[i..]
            .iter()
            .take_while(|s| s.shape == samples[i].shape)
            .count();
        if i > start && end - start > size {
            batches.push(&samples[start..i]);
            start = i;
        }
        while end - start > size {
            batches.push(&samples[start..start + size]);
            start += size;
        }
        i = end;
    }
    if start < samples.len() {
        batches.push(&samples[start..]);
    }
    batches
}

/// [`predict`] for one batch with a model.
fn predict_batch(
    model: &Model,
    device: &Device,
    shapes: &[PreparedShape],
    chunk: &[Sample],
) -> Vec<(Vec<f32>, Vec<Pose>)> {
    let batch = model.collate(shapes, chunk);
    let o = model.forward(&FitInput::from_batch(&batch, device));
    let c = batch.max_candidates;
    let scores: Vec<f32> = o
        .scores()
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .expect("scores");
    let poses: Vec<f32> = o
        .poses
        .into_data()
        .convert::<f32>()
        .try_to_vec()
        .expect("poses");
    chunk
        .iter()
        .enumerate()
        .map(|(bi, s)| {
            let m = s.toolkit.len();
            let sc = scores[bi * c..bi * c + m].to_vec();
            let ps = (0..m)
                .map(|j| Pose::from_array(&poses[(bi * c + j) * 7..(bi * c + j) * 7 + 7]))
                .collect();
            (sc, ps)
        })
        .collect()
}

/// One evaluated sample, as `--dump-predictions` writes it.
#[derive(Debug, Clone, Serialize)]
pub struct SampleRecord {
    /// Assembly id.
    pub shape: String,
    /// Missing parts.
    pub k: usize,
    /// Toolkit kind.
    pub toolkit_kind: &'static str,
    /// Missing part indices.
    pub missing: Vec<usize>,
    /// Toolkit candidates `{shape, part}`.
    pub toolkit: Vec<CandidateRecord>,
    /// Scores, one per candidate.
    pub scores: Vec<f32>,
    /// Selected toolkit indices.
    pub selected: Vec<usize>,
    /// Predicted poses `[tx,ty,tz,qw,qx,qy,qz]` of the selected candidates (normalised frame).
    pub poses: Vec<[f32; 7]>,
    /// With `--place slots`, how each selected candidate was placed: the slot's motion
    /// (`mirror x`, `half turn`, …) or `null` for its predicted pose (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub slots: Option<Vec<Option<&'static str>>>,
    /// Whether the two missing parts are geometrically identical (k = 2; Table 3).
    pub identical: bool,
    /// This sample's metrics.
    pub metrics: SampleMetrics,
}

/// A candidate's source.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CandidateRecord {
    /// Source shape id.
    pub shape: String,
    /// Part index in that shape.
    pub part: usize,
}

/// How to run an evaluation.
#[derive(Debug, Clone, Copy)]
pub struct EvalRun {
    /// Seed of the combinations and toolkits.
    pub seed: u64,
    /// Samples per forward pass.
    pub batch_size: usize,
    /// At most this many samples (spread evenly over the split); 0 = all.
    pub limit: usize,
    /// The missing parts are known (see `with_known_parts`).
    pub known_parts: bool,
    /// The frame the samples are shown in (see [`fit_data::frame`]); scores are always taken
    /// in the prepared frame.
    pub frame: Frame,
    /// Where the selected candidates are put.
    pub placement: Placement,
    /// How the candidates are ranked.
    pub selection: Selection,
}

/// Table 6's "pose pred" setting, where the ground-truth missing parts are known: the
/// selection is the oracle's (each missing part's own candidate, else an unused one of its
/// class) and only the poses are the predictor's.
pub(crate) fn with_known_parts(
    shapes: &[PreparedShape],
    samples: &[Sample],
    preds: Vec<(Vec<f32>, Vec<Pose>)>,
) -> Vec<(Vec<f32>, Vec<Pose>)> {
    let oracle = crate::eval::references::oracle(shapes, samples);
    preds
        .into_iter()
        .zip(oracle)
        .map(|((_, poses), (scores, _))| (scores, poses))
        .collect()
}

/// [`predict`] with the samples shown to the predictor in `frame`; the poses come back in the
/// prepared (shape) frame.
pub(crate) fn predict_in(
    frame: Frame,
    predictor: &Predictor,
    shapes: &[PreparedShape],
    samples: &[Sample],
    batch_size: usize,
) -> Vec<(Vec<f32>, Vec<Pose>)> {
    if frame == Frame::Shape {
        return predict(predictor, shapes, samples, batch_size);
    }
    let (local, moved, norms) = in_frame(shapes, samples, frame);
    predict(predictor, &local, &moved, batch_size)
        .into_iter()
        .zip(&norms)
        .map(|((scores, poses), n)| {
            let poses = poses.iter().map(|p| pose_to_shape_frame(p, n)).collect();
            (scores, poses)
        })
        .collect()
}

/// Predicts and scores samples (`run.seed` and `run.limit` are not used here). With
/// `known_parts`, the selection is given (`with_known_parts`) and MA, which then measures
/// nothing, is NaN ("n/a" in tables).
pub fn predict_and_score(
    predictor: &Predictor,
    shapes: &[PreparedShape],
    samples: &[Sample],
    kind: ToolkitKind,
    run: &EvalRun,
) -> Vec<SampleRecord> {
    let mut preds = predict_in(run.frame, predictor, shapes, samples, run.batch_size);
    if run.known_parts {
        preds = with_known_parts(shapes, samples, preds);
    }
    // Known parts select by the oracle: no bonus to add to its scores.
    let select = run.selection == Selection::Slots && !run.known_parts;
    let place = run.placement == Placement::Slots;
    let motions: Vec<Option<Vec<Option<&'static str>>>> = samples
        .par_iter()
        .zip(preds.par_iter_mut())
        .map(|(s, (scores, poses))| {
            if !select && !place {
                return None;
            }
            let assembly = slot_assembly(shapes, s);
            if select {
                select_by_slots(&assembly, shapes, s, scores);
            }
            place.then(|| {
                let selected = select_top_k(scores, s.missing.len());
                place_in_slots(&assembly, shapes, s, &selected, poses)
                    .into_iter()
                    .map(|slot| slot.map(|slot| slot.motion.name()))
                    .collect()
            })
        })
        .collect();
    let mut records = score_chunk(shapes, samples, &preds, kind);
    for (r, m) in records.iter_mut().zip(motions) {
        r.slots = m;
    }
    if run.known_parts {
        records.iter_mut().for_each(|r| r.metrics.ma = f64::NAN);
    }
    records
}

/// The evaluation samples of one (k, toolkit) setting, at most `limit` (0 = all), spread
/// evenly over the split rather than taken from its first shapes.
pub fn limited_samples(
    shapes: &[PreparedShape],
    k: usize,
    kind: ToolkitKind,
    seed: u64,
    limit: usize,
) -> Vec<Sample> {
    let samples = eval_samples(shapes, k, kind, seed);
    if limit == 0 || samples.len() <= limit {
        return samples;
    }
    let step = samples.len() as f64 / limit as f64;
    (0..limit)
        .map(|i| samples[(i as f64 * step) as usize].clone())
        .collect()
}

/// Evaluates one (k, toolkit) setting on a split.
pub fn evaluate(
    predictor: &Predictor,
    shapes: &[PreparedShape],
    k: usize,
    kind: ToolkitKind,
    run: EvalRun,
    progress: &indicatif::ProgressBar,
) -> Vec<SampleRecord> {
    let samples = limited_samples(shapes, k, kind, run.seed, run.limit);
    progress.set_length(progress.length().unwrap_or(0) + samples.len() as u64);
    let mut records = Vec::with_capacity(samples.len());
    // Chunks of whole assemblies too: `score_chunk` indexes each assembly's parts once a chunk.
    for chunk in assembly_batches(&samples, run.batch_size.max(1) * 4) {
        records.extend(predict_and_score(predictor, shapes, chunk, kind, &run));
        progress.inc(chunk.len() as u64);
    }
    records
}

/// Scores predicted samples (in parallel) into records. The posed parts of each assembly the
/// samples come from are indexed once for all of its samples.
pub fn score_chunk(
    shapes: &[PreparedShape],
    samples: &[Sample],
    preds: &[(Vec<f32>, Vec<Pose>)],
    kind: ToolkitKind,
) -> Vec<SampleRecord> {
    let mut assemblies: Vec<usize> = samples.iter().map(|s| s.shape).collect();
    assemblies.sort_unstable();
    assemblies.dedup();
    let indexes: HashMap<usize, PartsIndex> = assemblies
        .into_par_iter()
        .map(|i| (i, posed_parts_index(&shapes[i])))
        .collect();
    samples
        .par_iter()
        .zip(preds.par_iter())
        .map(|(s, (scores, poses))| {
            let r = score_sample_indexed(shapes, &indexes[&s.shape], s, scores, poses);
            let geo = &shapes[s.shape].geo_part_ids;
            SampleRecord {
                shape: shapes[s.shape].id.clone(),
                k: s.missing.len(),
                toolkit_kind: kind.name(),
                missing: s.missing.clone(),
                toolkit: s
                    .toolkit
                    .iter()
                    .map(|c| CandidateRecord {
                        shape: shapes[c.shape].id.clone(),
                        part: c.part,
                    })
                    .collect(),
                scores: scores.clone(),
                poses: r.selected.iter().map(|&j| poses[j].to_array()).collect(),
                selected: r.selected,
                slots: None,
                identical: s.missing.len() == 2 && geo[s.missing[0]] == geo[s.missing[1]],
                metrics: r.metrics,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fit_data::toolkit::Candidate;

    /// A box-shaped cloud of extents `e`, centred: its eight corners (symmetric under every
    /// sign flip of the axes, so slots reproduce it exactly).
    fn slab(e: [f32; 3]) -> Vec<fit_data::Point> {
        fit_data::synth::primitives::cuboid(e.map(|x| f64::from(x) / 2.0)).vertices
    }

    /// A table: four upright legs at the corners (parts 0–3) and a top (part 4).
    fn table() -> PreparedShape {
        let upright = |x: f32, z: f32| {
            let r = nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Vector3::z_axis(),
                std::f64::consts::FRAC_PI_2,
            );
            Pose::from_rotation(
                r.matrix(),
                nalgebra::Vector3::new(x as f64, -0.25, z as f64),
            )
        };
        let flat = Pose::from_rotation(
            nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Vector3::x_axis(),
                std::f64::consts::FRAC_PI_2,
            )
            .matrix(),
            nalgebra::Vector3::new(0.0, 0.02, 0.0),
        );
        let (leg, top) = (slab([0.5, 0.05, 0.05]), slab([0.9, 0.7, 0.04]));
        PreparedShape {
            id: "table".into(),
            part_pcs: vec![leg.clone(), leg.clone(), leg.clone(), leg, top],
            part_poses: vec![
                upright(-0.4, -0.3),
                upright(0.4, -0.3),
                upright(0.4, 0.3),
                upright(-0.4, 0.3),
                flat,
            ],
            part_ids: vec![0, 0, 0, 0, 1],
            geo_part_ids: vec![0, 0, 0, 0, 1],
            contact_points: vec![0.0; 5 * 5 * 4],
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.0, 0.0, 0.0, 1.0],
        }
    }

    fn candidate(part: usize, correct: bool) -> Candidate {
        Candidate {
            shape: if part < 5 { 0 } else { 1 },
            part: part % 5,
            correct,
        }
    }

    #[test]
    fn slots_rank_the_leg_first_and_put_it_in_the_free_corner() {
        // Shape 1's part 0 is a block unlike any part of the table.
        let mut other = table();
        other.part_pcs[0] = slab([0.2, 0.15, 0.1]);
        let shapes = vec![table(), other];
        // Leg 2 is missing; the box holds the block and the leg.
        let sample = Sample {
            shape: 0,
            missing: vec![2],
            toolkit: vec![candidate(5, false), candidate(2, true)],
        };
        // The model prefers the block and puts the leg far from its corner.
        let mut scores = vec![0.6, 0.3];
        let assembly = slot_assembly(&shapes, &sample);
        select_by_slots(&assembly, &shapes, &sample, &mut scores);
        assert_eq!(scores, vec![0.6, 0.3 + SLOT_BONUS]);
        let selected = select_top_k(&scores, 1);
        assert_eq!(selected, vec![1]);
        let mut poses = vec![Pose::IDENTITY; 2];
        let slots = place_in_slots(&assembly, &shapes, &sample, &selected, &mut poses);
        assert!(slots[0].is_some());
        let placed = poses[1].apply(&shapes[0].part_pcs[2]);
        let truth = shapes[0].posed_part(2);
        assert!(fit_data::chamfer::chamfer_dense(&placed, &truth) < 1e-9);
        // Scored through the metrics: right pick, right place.
        let r = metrics::score_sample(&shapes, &sample, &scores, &poses);
        assert_eq!((r.metrics.ma, r.metrics.pa), (1.0, 1.0));
    }

    #[test]
    fn a_spare_leg_gets_no_bonus_and_keeps_its_pose_when_every_corner_is_taken() {
        let shapes = vec![table(), table()];
        // The top is missing; the box holds another table's leg (a spare: all four corners
        // are taken) and the top.
        let sample = Sample {
            shape: 0,
            missing: vec![4],
            toolkit: vec![candidate(5, false), candidate(4, true)],
        };
        let mut scores = vec![0.6, 0.3];
        let assembly = slot_assembly(&shapes, &sample);
        select_by_slots(&assembly, &shapes, &sample, &mut scores);
        // The spare leg gets nothing, nor does the top: it matches no given part. (Had a top
        // been given, a second top would get the bonus: its mirror image about the box's
        // horizontal mid-plane lies on the floor, where nothing is, and the rule counts that
        // as room, as a bookcase's bottom board is such an image of its top.)
        assert_eq!(scores, vec![0.6, 0.3]);
        // Chosen anyway, the spare leg keeps the pose the model gave it.
        let mut poses = vec![Pose::IDENTITY; 2];
        let slots = place_in_slots(&assembly, &shapes, &sample, &[0], &mut poses);
        assert_eq!(slots, vec![None]);
        assert_eq!(poses[0], Pose::IDENTITY);
    }

    fn samples(runs: &[usize]) -> Vec<Sample> {
        runs.iter()
            .enumerate()
            .flat_map(|(shape, &n)| {
                (0..n).map(move |m| Sample {
                    shape,
                    missing: vec![m],
                    toolkit: Vec::new(),
                })
            })
            .collect()
    }

    #[test]
    fn assembly_batches_keep_each_assembly_whole_unless_it_outgrows_a_batch() {
        // Runs of samples per assembly, against batches of 32 and of 5.
        for (runs, size) in [
            (vec![11; 16], 32),
            (vec![11, 3, 40, 1, 32, 33, 7], 32),
            (vec![1; 9], 5),
            (vec![6, 4, 5, 12], 5),
            (vec![], 4),
        ] {
            let all = samples(&runs);
            let batches = assembly_batches(&all, size);
            // In order, nothing lost or repeated, none empty or over the size.
            let flat: Vec<(usize, usize)> = batches
                .iter()
                .flat_map(|b| b.iter().map(|s| (s.shape, s.missing[0])))
                .collect();
            let want: Vec<(usize, usize)> = all.iter().map(|s| (s.shape, s.missing[0])).collect();
            assert_eq!(flat, want, "{runs:?}");
            assert!(batches.iter().all(|b| !b.is_empty() && b.len() <= size));
            // An assembly spans several batches only when it has more samples than a batch.
            for (shape, &n) in runs.iter().enumerate() {
                let spans = batches
                    .iter()
                    .filter(|b| b.iter().any(|s| s.shape == shape))
                    .count();
                assert!(spans == 1 || n > size, "{runs:?}: assembly {shape} cut");
            }
            // Greedy: a batch closes only when the next assembly does not fit in it, or
            // inside an assembly that outgrows a batch.
            for w in batches.windows(2) {
                let next = w[1].iter().take_while(|s| s.shape == w[1][0].shape).count();
                let same = w[0].last().map(|s| s.shape) == Some(w[1][0].shape);
                assert!(
                    w[0].len() + next > size || same,
                    "{runs:?}: batches not filled"
                );
            }
        }
        // 16 assemblies of 11 samples in batches of 32: 8 batches of 22, none cut.
        let all = samples(&[11; 16]);
        let b = assembly_batches(&all, 32);
        assert_eq!(b.iter().map(|b| b.len()).collect::<Vec<_>>(), vec![22; 8]);
    }
}
