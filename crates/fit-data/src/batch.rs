//! Batches for the model: samples padded to the largest set of the batch, with masks.
//!
//! All buffers are row-major `f32` / `i64` vectors; their shapes are given per field with
//! `B` = batch size, `G` = most given parts, `C` = most candidates, `K` = most missing parts,
//! `n` = points per part. Padded slots are zero, with identity poses, and mask 0.

use crate::canonical::extents;
use crate::prepared::PreparedShape;
use crate::relations::{DEFAULT_EQUIVALENCE_TOLERANCE, equivalence_classes, position_indices};
use crate::toolkit::Sample;

/// A padded batch.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// B.
    pub size: usize,
    /// n.
    pub points: usize,
    /// G.
    pub max_given: usize,
    /// C.
    pub max_candidates: usize,
    /// K.
    pub max_missing: usize,
    /// `[B, G, n, 3]` given parts at their ground-truth poses (shape frame).
    pub given_points: Vec<f32>,
    /// `[B, G, 7]` given parts' poses.
    pub given_poses: Vec<f32>,
    /// `[B, G]` 1 for a real given part.
    pub given_mask: Vec<f32>,
    /// `[B, G]` index of the part's geometric class within the given parts and toolkit
    /// together (see [`Batch::collate`]).
    pub given_inter: Vec<i64>,
    /// `[B, G]` index of the part among the parts of its class.
    pub given_intra: Vec<i64>,
    /// `[B, C, n, 3]` candidates in their canonical frames.
    pub cand_points: Vec<f32>,
    /// `[B, C]` 1 for a real candidate.
    pub cand_mask: Vec<f32>,
    /// `[B, C]` 1 for a correct candidate (same shape and class as a missing part).
    pub cand_correct: Vec<f32>,
    /// `[B, C]` the candidate's geometric class (`geo_part_ids`) when it comes from the
    /// sample's own shape, else -1.
    pub cand_class: Vec<i64>,
    /// `[B, C]` geometric class index within the given parts and toolkit together.
    pub cand_inter: Vec<i64>,
    /// `[B, C]` index among the parts of its class (given parts counted first).
    pub cand_intra: Vec<i64>,
    /// `[B, K, n, 3]` missing parts in their canonical frames.
    pub missing_points: Vec<f32>,
    /// `[B, K, 7]` missing parts' ground-truth poses.
    pub missing_poses: Vec<f32>,
    /// `[B, K]` 1 for a real missing part.
    pub missing_mask: Vec<f32>,
    /// `[B, K]` the missing part's geometric class (`geo_part_ids`), -1 for padding.
    pub missing_class: Vec<i64>,
    /// `[B, 4]` each shape's symmetry plane `[nx, ny, nz, d]`.
    pub sym_plane: Vec<f32>,
}

const IDENTITY: [f32; 7] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// Class ids of a set of canonical clouds from geometry alone (no labels), so the same
/// computation serves a user's unlabelled parts.
pub fn geometric_classes(clouds: &[&[crate::Point]]) -> Vec<usize> {
    let ext: Vec<[f32; 3]> = clouds.iter().map(|c| extents(c)).collect();
    equivalence_classes(&vec![(); clouds.len()], &ext, DEFAULT_EQUIVALENCE_TOLERANCE)
}

/// Over which parts the part-aware position indices (geometric classes) are computed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassScope {
    /// Over the given parts and the toolkit together (given parts first): a candidate shares
    /// its class index with the given parts of the same geometry and its intra-class index
    /// counts them. This tells the model which candidates duplicate a given part.
    #[default]
    Joint,
    /// Over the given parts alone and over the toolkit alone: the indices say which parts of
    /// each set are identical to each other, not which candidates duplicate a given part.
    Separate,
}

/// Inter- and intra-class indices of the given parts and of the candidates of one sample.
fn class_indices(
    given: &[&[crate::Point]],
    toolkit: &[&[crate::Point]],
    scope: ClassScope,
) -> (Vec<usize>, Vec<usize>) {
    match scope {
        ClassScope::Joint => {
            let all: Vec<&[crate::Point]> = given.iter().chain(toolkit).copied().collect();
            position_indices(&geometric_classes(&all))
        }
        ClassScope::Separate => {
            let (mut inter, mut intra) = position_indices(&geometric_classes(given));
            let (ti, tj) = position_indices(&geometric_classes(toolkit));
            inter.extend(ti);
            intra.extend(tj);
            (inter, intra)
        }
    }
}

impl Batch {
    /// [`Batch::collate_with`] with the classes over given parts and toolkit together
    /// ([`ClassScope::Joint`]).
    pub fn collate(shapes: &[PreparedShape], samples: &[Sample]) -> Batch {
        Self::collate_with(shapes, samples, ClassScope::Joint)
    }

    /// Collates samples drawn from `shapes` (indices in the samples refer to `shapes`).
    ///
    /// Part-aware position indices are computed from canonical geometry only, over the sets
    /// `scope` names (see [`ClassScope`]).
    pub fn collate_with(shapes: &[PreparedShape], samples: &[Sample], scope: ClassScope) -> Batch {
        let n = shapes.first().map_or(0, PreparedShape::points_per_part);
        let widest = |f: &dyn Fn(&Sample) -> usize| samples.iter().map(f).max().unwrap_or(0).max(1);
        let g = widest(&|s| shapes[s.shape].num_parts() - s.missing.len());
        let c = widest(&|s| s.toolkit.len());
        let k = widest(&|s| s.missing.len());
        let mut out = Batch::empty(samples.len(), n, g, c, k);
        for (bi, s) in samples.iter().enumerate() {
            out.fill(bi, shapes, s, scope);
        }
        out
    }

    /// A batch of `b` samples, every slot padding: `g` given, `c` candidate and `k` missing
    /// slots of `n` points each.
    fn empty(b: usize, n: usize, g: usize, c: usize, k: usize) -> Batch {
        Batch {
            size: b,
            points: n,
            max_given: g,
            max_candidates: c,
            max_missing: k,
            given_points: vec![0.0; b * g * n * 3],
            given_poses: IDENTITY.repeat(b * g),
            given_mask: vec![0.0; b * g],
            given_inter: vec![0; b * g],
            given_intra: vec![0; b * g],
            cand_points: vec![0.0; b * c * n * 3],
            cand_mask: vec![0.0; b * c],
            cand_correct: vec![0.0; b * c],
            cand_class: vec![-1; b * c],
            cand_inter: vec![0; b * c],
            cand_intra: vec![0; b * c],
            missing_points: vec![0.0; b * k * n * 3],
            missing_poses: IDENTITY.repeat(b * k),
            missing_mask: vec![0.0; b * k],
            missing_class: vec![-1; b * k],
            sym_plane: vec![0.0; b * 4],
        }
    }

    /// Fills sample `bi`'s slots: its given parts at their poses, its candidates in their
    /// canonical frames, its missing parts with their targets, the classes over `scope`.
    fn fill(&mut self, bi: usize, shapes: &[PreparedShape], s: &Sample, scope: ClassScope) {
        let (n, g, c, k) = (
            self.points,
            self.max_given,
            self.max_candidates,
            self.max_missing,
        );
        let put = |dst: &mut [f32], slot: usize, pts: &[crate::Point]| {
            for (j, p) in pts.iter().enumerate() {
                dst[(slot * n + j) * 3..(slot * n + j) * 3 + 3].copy_from_slice(p);
            }
        };
        let shape = &shapes[s.shape];
        let given = s.given(shape.num_parts());
        let given_clouds: Vec<&[crate::Point]> = given
            .iter()
            .map(|&p| shape.part_pcs[p].as_slice())
            .collect();
        let cand_clouds: Vec<&[crate::Point]> = s
            .toolkit
            .iter()
            .map(|cand| shapes[cand.shape].part_pcs[cand.part].as_slice())
            .collect();
        let (inter, intra) = class_indices(&given_clouds, &cand_clouds, scope);
        for (gi, &p) in given.iter().enumerate() {
            let slot = bi * g + gi;
            put(&mut self.given_points, slot, &shape.posed_part(p));
            self.given_poses[slot * 7..slot * 7 + 7]
                .copy_from_slice(&shape.part_poses[p].to_array());
            self.given_mask[slot] = 1.0;
            self.given_inter[slot] = inter[gi] as i64;
            self.given_intra[slot] = intra[gi] as i64;
        }
        let ng = given.len();
        for (ci, cand) in s.toolkit.iter().enumerate() {
            let slot = bi * c + ci;
            put(&mut self.cand_points, slot, cand_clouds[ci]);
            self.cand_mask[slot] = 1.0;
            self.cand_correct[slot] = if cand.correct { 1.0 } else { 0.0 };
            if cand.shape == s.shape {
                self.cand_class[slot] = shape.geo_part_ids[cand.part];
            }
            self.cand_inter[slot] = inter[ng + ci] as i64;
            self.cand_intra[slot] = intra[ng + ci] as i64;
        }
        for (mi, &p) in s.missing.iter().enumerate() {
            let slot = bi * k + mi;
            put(&mut self.missing_points, slot, &shape.part_pcs[p]);
            self.missing_poses[slot * 7..slot * 7 + 7]
                .copy_from_slice(&shape.part_poses[p].to_array());
            self.missing_mask[slot] = 1.0;
            self.missing_class[slot] = shape.geo_part_ids[p];
        }
        self.sym_plane[bi * 4..bi * 4 + 4].copy_from_slice(&shape.sym_plane);
    }
}
