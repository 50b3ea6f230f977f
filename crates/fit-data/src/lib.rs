//! # fit-data
//!
//! The data side of FiT, flowing one way:
//! meshes → parts → assemblies → toolkits → batches.
//!
//! - [`partnet`]: PartNet's release layout (result json hierarchy, meta, split files).
//! - [`mesh`]: triangle meshes from OBJ (via `tobj`), validation.
//! - [`sampling`]: area-weighted surface sampling and farthest point sampling.
//! - [`canonical`]: shape normalisation, PCA part frames, poses.
//! - [`relations`]: geometric-equivalence classes, contacts, symmetry plane.
//! - [`prepared`]: the `.npz` per shape and the per-split manifest.
//! - [`prepare`]: the preparation pipeline behind `fit-data prepare`.
//! - [`synth`]: procedural chairs, tables and lamps written in PartNet's layout.
//! - [`toolkit`]: missing-part combinations and the original / blended / training toolkits.
//! - [`batch`]: padded, masked batches for the model (part-aware class scope).
//! - [`example`]: an incomplete procedural assembly and a box of parts (`fit-data example`).
//! - [`frame`]: the given-parts frame a user's assembly is normalised in.
//! - [`augment`]: training-time quarter turns and stretches of whole assemblies.
//! - [`slots`]: slot placement, a picked part put at a free mirror image of an identical given part.
//! - [`glb`]: binary glTF output (`completed.glb`), a named node per part.
//! - [`axes`]: up-axis conventions (the training frame is +Y up; a user's may be Z-up).
//! - [`assignment`]: minimum-cost assignment (Kuhn–Munkres), for the matcher and the metrics.
//! - `preview`, `cli` (feature `cli`, on by default): contact sheets of generated shapes
//!   (`fit-data synth --preview`), and the binaries' exit codes and progress bars.
//!
//! Nothing in this crate depends on a deep-learning framework: batches are plain
//! `Vec<f32>` buffers with their shapes, which the model crate turns into tensors.

pub mod assignment;
pub mod augment;
pub mod axes;
pub mod batch;
pub mod canonical;
pub mod chamfer;
#[cfg(feature = "cli")]
pub mod cli;
pub mod error;
pub mod example;
pub mod frame;
pub mod geometry;
pub mod glb;
pub mod import;
pub mod io;
pub mod mesh;
pub mod nn;
pub mod partnet;
pub mod prepare;
pub mod prepared;
#[cfg(feature = "cli")]
pub mod preview;
pub mod relations;
pub mod sampling;
pub mod slots;
pub mod stats;
pub mod synth;
pub mod toolkit;

pub use error::{DataError, Result};
pub use geometry::{Point, Pose};
pub use prepared::{Manifest, PreparedShape};

/// Version of the prepared-data format (`.npz` arrays + manifest). Bumped on any change
/// that makes older prepared folders unreadable or different in meaning.
/// Version 2: geometric classes (`geo_part_ids`) decided by geometry alone, labels ignored.
pub const FORMAT_VERSION: u32 = 2;

/// Default number of points sampled per part (the paper's `n_d`).
pub const DEFAULT_POINTS_PER_PART: usize = 1000;

/// Largest number of parts a shape may have (the paper's filter `(k, 20]`).
pub const MAX_PARTS: usize = 20;
