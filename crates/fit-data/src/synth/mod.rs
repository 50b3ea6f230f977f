//! `fit-data synth`: procedural furniture written in PartNet's release layout, so the real
//! loader, preparation and training run end to end without PartNet.
//!
//! Each category varies its structure (legs or star base, panel or slatted back, arms, …) and
//! its dimensions from shape to shape; shapes have several geometrically identical parts
//! (legs, slats, spokes), a mirror plane (x = 0) and parts that touch (slightly overlapping).
//! The same seed gives the same files.

pub mod builder;
pub mod chair;
pub mod lamp;
pub mod primitives;
pub mod table;
pub mod v2;

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::{DataError, Result};

/// The categories the first generator knows.
pub const CATEGORIES: [&str; 3] = ["chair", "table", "lamp"];

/// Which generator builds the shapes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Generator {
    /// The first generator (chairs, tables, lamps: straight members, exact mirror images),
    /// byte-identical to the one every procedural table of `docs/results.md` was made with.
    #[default]
    V1,
    /// The second generator ([`v2`]): furniture closer to real flat-pack furniture (chairs,
    /// tables, storage), compared with real models in `docs/data.md`.
    V2,
}

impl Generator {
    /// The categories this generator knows.
    pub fn categories(self) -> &'static [&'static str] {
        match self {
            Generator::V1 => &CATEGORIES,
            Generator::V2 => &v2::CATEGORIES,
        }
    }
}

impl std::str::FromStr for Generator {
    type Err = DataError;
    fn from_str(s: &str) -> Result<Generator> {
        match s {
            "v1" => Ok(Generator::V1),
            "v2" => Ok(Generator::V2),
            other => Err(DataError::Invalid(format!(
                "unknown generator '{other}' (expected v1 or v2)"
            ))),
        }
    }
}

/// Builds shape number `index` of `category` for `seed` with `generator` (deterministic).
pub fn build_with(
    generator: Generator,
    category: &str,
    index: usize,
    seed: u64,
) -> Result<builder::Spec> {
    if generator == Generator::V1 {
        return build(category, index, seed);
    }
    let h = crate::prepare::stable_hash(&[
        b"synth-v2",
        category.as_bytes(),
        &seed.to_le_bytes(),
        &(index as u64).to_le_bytes(),
    ]);
    let mut rng = ChaCha8Rng::seed_from_u64(h);
    v2::build(category, &mut rng, crate::MAX_PARTS).ok_or_else(|| {
        DataError::Invalid(format!(
            "unknown category '{category}' for generator v2 (expected one of {})",
            v2::CATEGORIES.join(", ")
        ))
    })
}

/// Builds shape number `index` of `category` for `seed` (deterministic).
pub fn build(category: &str, index: usize, seed: u64) -> Result<builder::Spec> {
    let h = crate::prepare::stable_hash(&[
        b"synth",
        category.as_bytes(),
        &seed.to_le_bytes(),
        &(index as u64).to_le_bytes(),
    ]);
    let mut rng = ChaCha8Rng::seed_from_u64(h);
    match category {
        "chair" => Ok(chair::chair(&mut rng, crate::MAX_PARTS)),
        "table" => Ok(table::table(&mut rng, crate::MAX_PARTS)),
        "lamp" => Ok(lamp::lamp(&mut rng, crate::MAX_PARTS)),
        other => Err(DataError::Invalid(format!(
            "unknown category '{other}' (expected one of {})",
            CATEGORIES.join(", ")
        ))),
    }
}

/// PartNet-style numeric annotation id of shape `index` (category prefix 1/2/3).
pub fn anno_id(category: &str, index: usize) -> String {
    let prefix = match category {
        "storage" => 4,
        _ => CATEGORIES
            .iter()
            .position(|c| *c == category)
            .map_or(9, |p| p + 1),
    };
    format!("{prefix}{index:05}")
}

/// Writes `count` shapes of `category` under `out` plus the split files (70/20/10 in index
/// order, at least one shape per split when `count >= 3`). Returns the ids per split. The
/// meshes are +Y up, PartNet's convention; [`generate_up`] writes them with another up axis.
pub fn generate(category: &str, count: usize, seed: u64, out: &Path) -> Result<[Vec<String>; 3]> {
    generate_up(category, count, seed, out, crate::axes::UpAxis::Y)
}

/// [`generate`] with the meshes written in a frame whose up axis is `up` (test data for a
/// user's Z-up models: the same shapes, turned).
pub fn generate_up(
    category: &str,
    count: usize,
    seed: u64,
    out: &Path,
    up: crate::axes::UpAxis,
) -> Result<[Vec<String>; 3]> {
    generate_with(Generator::V1, category, count, seed, out, up)
}

/// [`generate_up`] with the shapes of `generator`.
pub fn generate_with(
    generator: Generator,
    category: &str,
    count: usize,
    seed: u64,
    out: &Path,
    up: crate::axes::UpAxis,
) -> Result<[Vec<String>; 3]> {
    let category = category.to_lowercase();
    let known = generator.categories();
    if !known.contains(&category.as_str()) {
        return Err(DataError::Invalid(format!(
            "unknown category '{category}' for generator {} (expected one of {})",
            match generator {
                Generator::V1 => "v1",
                Generator::V2 => "v2",
            },
            known.join(", ")
        )));
    }
    if count > 99_999 {
        return Err(DataError::Invalid(format!(
            "--count {count} is more than the 99999 shapes ids allow"
        )));
    }
    (0..count).into_par_iter().try_for_each(|i| {
        builder::write_shape(
            out,
            &anno_id(&category, i),
            &category,
            build_with(generator, &category, i, seed)?,
            up,
        )
    })?;
    let n_val = if count >= 3 {
        ((count as f64 * 0.2).round() as usize).max(1)
    } else {
        0
    };
    let n_test = if count >= 3 {
        ((count as f64 * 0.1).round() as usize).max(1)
    } else {
        0
    };
    let n_train = count - n_val - n_test;
    let ids: Vec<String> = (0..count).map(|i| anno_id(&category, i)).collect();
    let splits = [
        ids[..n_train].to_vec(),
        ids[n_train..n_train + n_val].to_vec(),
        ids[n_train + n_val..].to_vec(),
    ];
    crate::partnet::write_splits(&out.join("train_val_test_split"), &category, &splits)?;
    Ok(splits)
}
