//! Shared helpers of the model tests: small configs, random shapes with repeated classes,
//! training samples.
#![allow(dead_code)]

use burn::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use fit_data::geometry::Pose;
use fit_data::prepared::PreparedShape;
use fit_data::toolkit::Sample;
use fit_model::FitConfig;

pub const N: usize = 32;

pub fn small_config() -> FitConfig {
    FitConfig {
        pointnet: vec![16, 32],
        position_dim: 4,
        heads: 2,
        encoder_layers: 2,
        decoder_layers: 2,
        ff_dim: 64,
        head_hidden: 32,
        ..FitConfig::default()
    }
}

/// A random shape: `classes[i]` is part i's geometric class; identical classes get identical
/// canonical clouds. Poses are random.
pub fn shape(seed: u64, classes: &[i64]) -> PreparedShape {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let base: Vec<Vec<[f32; 3]>> = (0..=*classes.iter().max().unwrap())
        .map(|c| {
            (0..N)
                .map(|_| {
                    [
                        rng.random::<f32>() * 0.3 * (c + 1) as f32,
                        rng.random::<f32>() * 0.1,
                        rng.random::<f32>() * 0.05,
                    ]
                })
                .collect()
        })
        .collect();
    let p = classes.len();
    PreparedShape {
        id: format!("s{seed}"),
        part_pcs: classes.iter().map(|&c| base[c as usize].clone()).collect(),
        part_poses: (0..p)
            .map(|_| {
                Pose::from_array(&[
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                    rng.random(),
                    rng.random(),
                    rng.random(),
                    rng.random(),
                ])
            })
            .collect(),
        part_ids: classes.to_vec(),
        geo_part_ids: classes.to_vec(),
        contact_points: vec![0.0; p * p * 4],
        sym_plane: [1.0, 0.0, 0.0, 0.0],
        normalisation: [0.0, 0.0, 0.0, 1.0],
    }
}

pub fn shapes() -> Vec<PreparedShape> {
    vec![
        shape(1, &[0, 0, 0, 0, 1, 2]),
        shape(2, &[0, 1, 1, 2, 3, 3, 3, 4]),
        shape(3, &[0, 1, 2]),
    ]
}

pub fn samples(shapes: &[PreparedShape], seed: u64) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    fit_data::toolkit::training_samples(
        shapes,
        &(0..shapes.len()).collect::<Vec<_>>(),
        2,
        20,
        &mut rng,
    )
}

pub fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec().unwrap()
}
