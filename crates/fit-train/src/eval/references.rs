//! References that need no training, scored by the same metric code as the model:
//! - random selection: seeded uniform scores, identity poses;
//! - the oracle: selects exactly the right parts (one candidate of the missing part's own shape
//!   and geometric class per missing part) and places each with the ground-truth pose of the
//!   missing part it stands for. Candidates of one class share a canonical cloud up to sampling,
//!   so this is the best rigid placement the data offers: the oracle's PA / CA / SCD bound what
//!   any model can reach on these metrics (its PA is below 100 % only where interchangeable
//!   parts were sampled differently).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::Sample;

/// Random scores and identity poses.
pub fn random(seed: u64, samples: &[Sample]) -> Vec<(Vec<f32>, Vec<Pose>)> {
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let mut rng = ChaCha8Rng::seed_from_u64(fit_data::prepare::stable_hash(&[
                b"random",
                &seed.to_le_bytes(),
                &(i as u64).to_le_bytes(),
            ]));
            (
                (0..s.toolkit.len()).map(|_| rng.random::<f32>()).collect(),
                vec![Pose::IDENTITY; s.toolkit.len()],
            )
        })
        .collect()
}

/// The oracle's scores (1 for the chosen candidates, 0 otherwise) and poses.
pub fn oracle(shapes: &[PreparedShape], samples: &[Sample]) -> Vec<(Vec<f32>, Vec<Pose>)> {
    samples
        .iter()
        .map(|s| {
            let own = &shapes[s.shape];
            let mut scores = vec![0.0f32; s.toolkit.len()];
            let mut poses = vec![Pose::IDENTITY; s.toolkit.len()];
            let mut taken = vec![false; s.toolkit.len()];
            for &m in &s.missing {
                // Prefer the missing part itself, else any unused part of its class.
                let class = own.geo_part_ids[m];
                let pick = (0..s.toolkit.len())
                    .filter(|&j| !taken[j] && s.toolkit[j].shape == s.shape)
                    .filter(|&j| own.geo_part_ids[s.toolkit[j].part] == class)
                    .min_by_key(|&j| usize::from(s.toolkit[j].part != m));
                if let Some(j) = pick {
                    taken[j] = true;
                    scores[j] = 1.0;
                    poses[j] = own.part_poses[m];
                }
            }
            (scores, poses)
        })
        .collect()
}
