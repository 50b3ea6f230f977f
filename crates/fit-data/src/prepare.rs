//! `fit-data prepare`: PartNet-layout shapes → one `.npz` per shape + a manifest per split.
//!
//! Per shape: read the hierarchy, keep shapes whose leaf count is in `(min_parts_exclusive,
//! max_parts]`, load and merge each leaf's meshes, normalise the shape (bbox centre, unit
//! diagonal), sample each part's surface (area-weighted, `dense_points`), farthest-point-sample
//! it to `points_per_part`, canonicalise it with PCA, then compute geometric-equivalence
//! classes, contacts and the symmetry plane. Shapes run in parallel; files are written
//! atomically; shapes already prepared with the same settings are reused unless `force`.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::canonical::{Normalisation, canonicalise};
use crate::error::MeshProblem;
use crate::mesh::TriMesh;
use crate::partnet::{self, Leaf, Split};
use crate::prepared::{Manifest, ManifestShape, PrepareSettings, PreparedShape, SkippedShape};
use crate::relations::{
    SYMMETRY_SAMPLE, contact_points, fps_prefix_sample, geometric_classes, symmetry_plane,
};
use crate::{DataError, Result};

/// Why a shape was left out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SkipReason {
    /// The shape folder named by a split file does not exist.
    MissingShape,
    /// `meta.json` or the hierarchy json cannot be read or parsed.
    UnreadableJson,
    /// A mesh file named by the hierarchy does not exist.
    MissingMesh,
    /// A mesh file cannot be parsed as OBJ.
    UnreadableMesh,
    /// A part has no faces (or no objs).
    EmptyMesh,
    /// A mesh has NaN or infinite coordinates.
    NanMesh,
    /// A part has zero surface area or broken face indices.
    DegeneratePart,
    /// A mesh's coordinates are too large to normalise in f32.
    TooLargeMesh,
    /// Not more than `min_parts_exclusive` parts.
    TooFewParts,
    /// More than `max_parts` parts.
    TooManyParts,
}

impl SkipReason {
    /// The key used in manifests and reports.
    pub fn key(self) -> &'static str {
        match self {
            SkipReason::MissingShape => "missing_shape",
            SkipReason::UnreadableJson => "unreadable_json",
            SkipReason::MissingMesh => "missing_mesh",
            SkipReason::UnreadableMesh => "unreadable_mesh",
            SkipReason::EmptyMesh => "empty_mesh",
            SkipReason::NanMesh => "nan_mesh",
            SkipReason::DegeneratePart => "degenerate_part",
            SkipReason::TooLargeMesh => "too_large_mesh",
            SkipReason::TooFewParts => "too_few_parts",
            SkipReason::TooManyParts => "too_many_parts",
        }
    }

    fn of_mesh(problem: &MeshProblem) -> SkipReason {
        match problem {
            MeshProblem::Missing => SkipReason::MissingMesh,
            MeshProblem::Unreadable(_) => SkipReason::UnreadableMesh,
            MeshProblem::Empty => SkipReason::EmptyMesh,
            MeshProblem::NonFinite => SkipReason::NanMesh,
            MeshProblem::TooLarge(_) => SkipReason::TooLargeMesh,
            MeshProblem::Degenerate | MeshProblem::BadIndex(_) => SkipReason::DegeneratePart,
        }
    }
}

/// A skipped shape: why, and a one-line detail naming the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Skip {
    /// Reason.
    pub reason: SkipReason,
    /// Detail naming the file and the problem.
    pub detail: String,
}

impl Skip {
    fn new(reason: SkipReason, detail: impl std::fmt::Display) -> Skip {
        Skip {
            reason,
            detail: detail.to_string(),
        }
    }
}

/// Options of a preparation run.
#[derive(Debug, Clone)]
pub struct PrepareOptions {
    /// PartNet-layout root (`<anno_id>/` folders).
    pub partnet: PathBuf,
    /// Category (case-insensitive, e.g. `chair`).
    pub category: String,
    /// Output folder.
    pub out: PathBuf,
    /// Split files folder; default `partnet/train_val_test_split`.
    pub split_dir: Option<PathBuf>,
    /// Sampling and filtering settings.
    pub settings: PrepareSettings,
    /// Recompute shapes even when already prepared.
    pub force: bool,
    /// Show a progress bar.
    pub progress: bool,
}

impl PrepareOptions {
    /// Preparing `category` of the PartNet-layout folder `partnet` into `out` with the
    /// defaults of `fit-data prepare` (its split files, no progress bar).
    pub fn new(partnet: &Path, category: &str, out: &Path) -> PrepareOptions {
        PrepareOptions {
            partnet: partnet.to_path_buf(),
            category: category.to_string(),
            out: out.to_path_buf(),
            split_dir: None,
            settings: PrepareSettings::defaults(),
            force: false,
            progress: false,
        }
    }
}

impl PrepareSettings {
    /// The defaults of `fit-data prepare`.
    pub fn defaults() -> PrepareSettings {
        PrepareSettings {
            points_per_part: crate::DEFAULT_POINTS_PER_PART,
            dense_points: 10 * crate::DEFAULT_POINTS_PER_PART,
            min_parts_exclusive: 1,
            max_parts: crate::MAX_PARTS,
            contact_threshold: crate::relations::DEFAULT_CONTACT_THRESHOLD,
            equivalence_tolerance: crate::relations::DEFAULT_EQUIVALENCE_TOLERANCE,
            equivalence_chamfer: crate::relations::DEFAULT_EQUIVALENCE_CHAMFER,
            seed: 0,
        }
    }

    fn check(&self) -> Result<()> {
        if self.points_per_part == 0 || self.dense_points < self.points_per_part {
            return Err(DataError::Invalid(format!(
                "points per part must be positive and at most the dense sample count (got {} and {})",
                self.points_per_part, self.dense_points
            )));
        }
        if self.min_parts_exclusive >= self.max_parts {
            return Err(DataError::Invalid(format!(
                "part-count bounds ({}, {}] are empty",
                self.min_parts_exclusive, self.max_parts
            )));
        }
        Ok(())
    }
}

/// What a split's preparation did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SplitReport {
    /// Shapes written (newly prepared).
    pub prepared: usize,
    /// Shapes reused from an earlier run.
    pub reused: usize,
    /// Skips by reason key.
    pub skip_counts: BTreeMap<String, usize>,
}

/// What a whole run did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PrepareReport {
    /// Per split.
    pub splits: BTreeMap<Split, SplitReport>,
    /// Folders whose `meta.json` could not be read (category unknown, so in no split).
    pub unreadable_meta: Vec<String>,
    /// Number of semantic classes.
    pub classes: usize,
    /// Where the split came from: the split files read, or the seeded split made because
    /// none of the category's three files was found (naming the first one looked for).
    pub split_source: String,
}

/// One shape folder of the listing, with its hierarchy read (or why it cannot be).
struct ShapeInput {
    id: String,
    dir: PathBuf,
    split: Split,
    leaves: std::result::Result<Vec<Leaf>, Skip>,
}

/// Runs the preparation: read every listed shape's hierarchy (phase 1, cheap), prepare or
/// reuse each readable shape (phase 2), write one manifest per split.
pub fn prepare(opts: &PrepareOptions) -> Result<PrepareReport> {
    opts.settings.check()?;
    let category = opts.category.to_lowercase();
    let mut report = PrepareReport::default();
    let listing = discover(opts, &category, &mut report)?;
    let inputs: Vec<ShapeInput> = listing
        .into_par_iter()
        .map(|(id, dir, split)| {
            let leaves = read_leaves(&dir, &opts.settings);
            ShapeInput {
                id,
                dir,
                split,
                leaves,
            }
        })
        .collect();
    let vocabulary: Vec<String> = inputs
        .iter()
        .filter_map(|c| c.leaves.as_ref().ok())
        .flatten()
        .map(|l| l.label.clone())
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    report.classes = vocabulary.len();
    let reusable = if opts.force {
        HashMap::new()
    } else {
        reusable_shapes(opts, &category, &vocabulary)
    };
    let outcomes = prepare_all(opts, &inputs, &vocabulary, &reusable)?;
    for split in Split::ALL {
        let rep = write_manifest(opts, split, &category, &vocabulary, &inputs, &outcomes)?;
        report.splits.insert(split, rep);
    }
    Ok(report)
}

/// A shape's parts (the leaves of its hierarchy), or why it is skipped.
fn read_leaves(dir: &Path, s: &PrepareSettings) -> std::result::Result<Vec<Leaf>, Skip> {
    if !dir.is_dir() {
        return Err(Skip::new(
            SkipReason::MissingShape,
            format!("{}: shape folder does not exist", dir.display()),
        ));
    }
    let roots =
        partnet::read_hierarchy(dir).map_err(|e| Skip::new(SkipReason::UnreadableJson, e))?;
    let leaves = partnet::leaves(&roots);
    if leaves.len() <= s.min_parts_exclusive {
        return Err(Skip::new(
            SkipReason::TooFewParts,
            format!(
                "{}: {} parts, need more than {}",
                dir.display(),
                leaves.len(),
                s.min_parts_exclusive
            ),
        ));
    }
    if leaves.len() > s.max_parts {
        return Err(Skip::new(
            SkipReason::TooManyParts,
            format!(
                "{}: {} parts, at most {} allowed",
                dir.display(),
                leaves.len(),
                s.max_parts
            ),
        ));
    }
    Ok(leaves)
}

/// Shapes of earlier manifests in the output folder whose settings, vocabulary and category
/// match: candidates for reuse (each still checked against its source fingerprint).
fn reusable_shapes(
    opts: &PrepareOptions,
    category: &str,
    vocabulary: &[String],
) -> HashMap<String, ManifestShape> {
    Split::ALL
        .iter()
        .filter_map(|&sp| Manifest::read(&opts.out, sp).ok())
        .filter(|m| {
            m.settings == opts.settings && m.classes == vocabulary && m.category == category
        })
        .flat_map(|m| m.shapes.into_iter().map(|sh| (sh.id.clone(), sh)))
        .collect()
}

/// What became of one shape: its manifest line and whether it was reused, or its skip.
type Outcome = std::result::Result<(ManifestShape, bool), Skip>;

/// Phase 2: every readable shape prepared (or reused when its fingerprint matches). A skip is
/// about the input shape; a failure to write the output stops the run.
fn prepare_all(
    opts: &PrepareOptions,
    inputs: &[ShapeInput],
    vocabulary: &[String],
    reusable: &HashMap<String, ManifestShape>,
) -> Result<Vec<Outcome>> {
    let class_of: HashMap<&str, i64> = vocabulary
        .iter()
        .enumerate()
        .map(|(i, l)| (l.as_str(), i as i64))
        .collect();
    // The bar comes with the `cli` feature (the application side); without it, no output.
    #[cfg(feature = "cli")]
    let bar = crate::cli::progress_bar(
        inputs.iter().filter(|c| c.leaves.is_ok()).count() as u64,
        opts.progress,
        "prepare [{bar:40}] {pos}/{len} shapes ({per_sec}, eta {eta})",
    );
    let outcomes = inputs
        .par_iter()
        .map(|c| -> Result<Outcome> {
            let Ok(leaves) = c.leaves.as_ref() else {
                return Ok(Err(c.leaves.clone().unwrap_err()));
            };
            let outcome = prepare_or_reuse(opts, c, leaves, &class_of, reusable);
            #[cfg(feature = "cli")]
            bar.inc(1);
            outcome
        })
        .collect::<Result<Vec<_>>>()?;
    #[cfg(feature = "cli")]
    bar.finish_and_clear();
    Ok(outcomes)
}

/// One readable shape: reused when an earlier manifest has it with the same source
/// fingerprint and its file is there, else prepared and written.
fn prepare_or_reuse(
    opts: &PrepareOptions,
    c: &ShapeInput,
    leaves: &[Leaf],
    class_of: &HashMap<&str, i64>,
    reusable: &HashMap<String, ManifestShape>,
) -> Result<Outcome> {
    let out_dir = opts.out.join(c.split.name());
    let file = format!("{}.npz", c.id);
    // Unreadable inputs have no fingerprint: the shape is prepared (and skipped with the
    // reason) instead of served from an earlier run.
    let source = source_fingerprint(&c.dir, leaves).unwrap_or(0);
    if let Some(prev) = reusable
        .get(&c.id)
        .filter(|prev| source != 0 && prev.source == source)
        .filter(|_| out_dir.join(&file).is_file())
    {
        return Ok(Ok((prev.clone(), true)));
    }
    match prepare_shape(&c.id, &c.dir, leaves, &opts.settings, class_of) {
        Ok((shape, residual)) => {
            shape.write_npz(&out_dir.join(&file))?;
            Ok(Ok((
                ManifestShape {
                    id: c.id.clone(),
                    file,
                    num_parts: leaves.len(),
                    labels: leaves.iter().map(|l| l.label.clone()).collect(),
                    sym_residual: residual,
                    source,
                },
                false,
            )))
        }
        Err(skip) => Ok(Err(skip)),
    }
}

/// Writes one split's manifest (its shapes, and its skips counted by reason).
fn write_manifest(
    opts: &PrepareOptions,
    split: Split,
    category: &str,
    vocabulary: &[String],
    inputs: &[ShapeInput],
    outcomes: &[Outcome],
) -> Result<SplitReport> {
    let mut manifest = Manifest {
        format_version: crate::FORMAT_VERSION,
        category: category.to_string(),
        split,
        classes: vocabulary.to_vec(),
        normalisation:
            "bbox centre at the origin, bbox diagonal 1 (p' = (p - c) / s, see `normalisation`)"
                .into(),
        settings: opts.settings.clone(),
        shapes: Vec::new(),
        skip_counts: BTreeMap::new(),
        skipped: Vec::new(),
    };
    let mut rep = SplitReport::default();
    for (c, o) in inputs
        .iter()
        .zip(outcomes)
        .filter(|(c, _)| c.split == split)
    {
        match o {
            Ok((shape, reused)) => {
                if *reused {
                    rep.reused += 1
                } else {
                    rep.prepared += 1
                }
                manifest.shapes.push(shape.clone());
            }
            Err(skip) => {
                *manifest
                    .skip_counts
                    .entry(skip.reason.key().to_string())
                    .or_default() += 1;
                manifest.skipped.push(SkippedShape {
                    id: c.id.clone(),
                    reason: skip.reason.key().into(),
                    detail: skip.detail.clone(),
                });
            }
        }
    }
    rep.skip_counts = manifest.skip_counts.clone();
    crate::io::write_json(&Manifest::path(&opts.out, split), &manifest)?;
    Ok(rep)
}

/// The shapes of the category with their split: from the split files when present, else a
/// seeded 70/20/10 split of the category's folders (sorted by id, shuffled with `seed`).
fn discover(
    opts: &PrepareOptions,
    category: &str,
    report: &mut PrepareReport,
) -> Result<Vec<(String, PathBuf, Split)>> {
    let split_dir = opts
        .split_dir
        .clone()
        .unwrap_or_else(|| opts.partnet.join("train_val_test_split"));
    if let Some(ids) = partnet::read_splits(&split_dir, category)? {
        report.split_source = format!(
            "split files {}",
            partnet::split_file(&split_dir, category, Split::Train)
                .with_extension("")
                .with_extension("{train,val,test}.json")
                .display()
        );
        return Ok(Split::ALL
            .iter()
            .zip(ids)
            .flat_map(|(&split, list)| list.into_iter().map(move |id| (id, split)))
            .map(|(id, split)| (id.clone(), opts.partnet.join(&id), split))
            .collect());
    }
    let entries = std::fs::read_dir(&opts.partnet).map_err(|e| DataError::io(&opts.partnet, e))?;
    let mut ids = Vec::new();
    let mut others: BTreeMap<String, usize> = BTreeMap::new();
    for entry in entries {
        let entry = entry.map_err(|e| DataError::io(&opts.partnet, e))?;
        let dir = entry.path();
        if !dir.join("meta.json").is_file() {
            continue;
        }
        match partnet::read_meta(&dir) {
            Ok(meta) if partnet::same_category(&meta.model_cat, category) => {
                ids.push(entry.file_name().to_string_lossy().into_owned())
            }
            Ok(meta) => *others.entry(meta.model_cat.to_lowercase()).or_default() += 1,
            Err(e) => report.unreadable_meta.push(e.to_string()),
        }
    }
    if ids.is_empty() {
        let found: Vec<String> = others.iter().map(|(c, n)| format!("{c} ({n})")).collect();
        return Err(DataError::Invalid(format!(
            "{}: no shape of category '{category}'; categories found: {}",
            opts.partnet.display(),
            if found.is_empty() {
                "none (no folder with a readable meta.json)".to_string()
            } else {
                found.join(", ")
            }
        )));
    }
    report.split_source = format!(
        "a seeded 70/20/10 split (seed {}): no {} found",
        opts.settings.seed,
        partnet::split_file(&split_dir, category, Split::Train).display()
    );
    ids.sort();
    ids.shuffle(&mut ChaCha8Rng::seed_from_u64(opts.settings.seed));
    let n = ids.len();
    let n_train = (n as f64 * 0.7).round() as usize;
    let n_val = ((n as f64 * 0.2).round() as usize).min(n - n_train);
    Ok(ids
        .into_iter()
        .enumerate()
        .map(|(i, id)| {
            let split = if i < n_train {
                Split::Train
            } else if i < n_train + n_val {
                Split::Val
            } else {
                Split::Test
            };
            (id.clone(), opts.partnet.join(&id), split)
        })
        .collect())
}

/// A content hash of a shape's inputs: its hierarchy JSON and the bytes of every mesh its
/// leaves name, in order. An edited, replaced or broken file changes it, so a preparation
/// never reuses a shape whose source changed. `None` when a file cannot be read.
pub fn source_fingerprint(dir: &Path, leaves: &[Leaf]) -> Option<u64> {
    let hierarchy = partnet::HIERARCHY_FILES
        .iter()
        .map(|f| dir.join(f))
        .find(|p| p.is_file())?;
    let mut files = vec![std::fs::read(hierarchy).ok()?];
    for leaf in leaves {
        for obj in &leaf.objs {
            files.push(std::fs::read(dir.join("objs").join(format!("{obj}.obj"))).ok()?);
        }
    }
    let parts: Vec<&[u8]> = files.iter().map(Vec::as_slice).collect();
    Some(stable_hash(&parts).max(1))
}

/// A stable 64-bit hash (FNV-1a) so seeds do not depend on the platform or the Rust version.
pub fn stable_hash(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for &b in *p {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Loads one leaf's meshes (merged) and validates them.
pub fn load_leaf(dir: &Path, leaf: &Leaf) -> std::result::Result<TriMesh, Skip> {
    if leaf.objs.is_empty() {
        return Err(Skip::new(
            SkipReason::EmptyMesh,
            format!(
                "{}: part '{}' (node {}) lists no objs",
                dir.display(),
                leaf.label,
                leaf.node_id
            ),
        ));
    }
    let mut mesh = TriMesh::default();
    for obj in &leaf.objs {
        let path = dir.join("objs").join(format!("{obj}.obj"));
        let m = crate::mesh::load_obj(&path).map_err(|e| match &e {
            DataError::Mesh { problem, .. } => {
                Skip::new(SkipReason::of_mesh(problem), e.to_string())
            }
            _ => Skip::new(SkipReason::UnreadableMesh, e.to_string()),
        })?;
        // An empty or NaN file is a problem of that file, even when other objs of the part are fine.
        match m.validate() {
            Err(
                p @ (MeshProblem::Empty
                | MeshProblem::NonFinite
                | MeshProblem::TooLarge(_)
                | MeshProblem::BadIndex(_)),
            ) => {
                return Err(Skip::new(
                    SkipReason::of_mesh(&p),
                    format!("{}: part '{}': {p}", path.display(), leaf.label),
                ));
            }
            _ => mesh.append(&m),
        }
    }
    mesh.validate().map_err(|p| {
        let files: Vec<String> = leaf.objs.iter().map(|o| format!("objs/{o}.obj")).collect();
        Skip::new(
            SkipReason::of_mesh(&p),
            format!(
                "{}/{}: part '{}': {p}",
                dir.display(),
                files.join("+"),
                leaf.label
            ),
        )
    })?;
    Ok(mesh)
}

/// Prepares one shape from its leaves; returns the shape and its symmetry residual.
pub fn prepare_shape(
    id: &str,
    dir: &Path,
    leaves: &[Leaf],
    s: &PrepareSettings,
    class_of: &HashMap<&str, i64>,
) -> std::result::Result<(PreparedShape, f64), Skip> {
    let meshes = leaves
        .iter()
        .map(|l| load_leaf(dir, l))
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let labels: Vec<&str> = leaves.iter().map(|l| l.label.as_str()).collect();
    let part_ids = labels
        .iter()
        .map(|l| class_of.get(l).copied().unwrap_or(-1))
        .collect();
    let (shape, residual) = prepare_meshes(id, &meshes, s);
    Ok((PreparedShape { part_ids, ..shape }, residual))
}

/// The geometric core of preparation, shared with user inputs: meshes of one shape (in any
/// frame and units) → prepared parts. `part_ids` are left at -1 for the caller to fill.
pub fn prepare_meshes(id: &str, meshes: &[TriMesh], s: &PrepareSettings) -> (PreparedShape, f64) {
    prepare_meshes_with(id, meshes, s, &Normalisation::of_meshes(meshes))
}

/// [`prepare_meshes`] under a given normalisation (`fit-complete` prepares a user's loose
/// candidates at the scale of their assembly).
pub fn prepare_meshes_with(
    id: &str,
    meshes: &[TriMesh],
    s: &PrepareSettings,
    norm: &Normalisation,
) -> (PreparedShape, f64) {
    let norm = *norm;
    let (fps, dense): (Vec<Vec<crate::Point>>, Vec<Vec<crate::Point>>) = meshes
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let m = m.map_vertices(|p| norm.apply(p));
            let seed = stable_hash(&[
                &s.seed.to_le_bytes(),
                id.as_bytes(),
                &(i as u64).to_le_bytes(),
            ]);
            crate::sampling::sample_part(
                &m,
                s.points_per_part,
                s.dense_points,
                &mut ChaCha8Rng::seed_from_u64(seed),
            )
        })
        .unzip();
    let canon: Vec<_> = fps.iter().map(|f| canonicalise(f)).collect();
    let clouds: Vec<&[crate::Point]> = canon.iter().map(|c| c.points.as_slice()).collect();
    let geo = geometric_classes(&clouds, s.equivalence_tolerance, s.equivalence_chamfer);
    let poses: Vec<crate::Pose> = canon.iter().map(|c| c.pose).collect();
    let contacts = contact_points(&fps, &dense, &poses, s.contact_threshold);
    let sym = symmetry_plane(&fps_prefix_sample(&fps, SYMMETRY_SAMPLE));
    let shape = PreparedShape {
        id: id.to_string(),
        part_pcs: canon.into_iter().map(|c| c.points).collect(),
        part_poses: poses,
        part_ids: vec![-1; meshes.len()],
        geo_part_ids: geo.into_iter().map(|g| g as i64).collect(),
        contact_points: contacts,
        sym_plane: sym.plane.to_array(),
        normalisation: [norm.centre[0], norm.centre[1], norm.centre[2], norm.scale],
    };
    (shape, sym.residual)
}
