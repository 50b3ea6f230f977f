//! `fit-data import`: real furniture — a folder per item of part meshes, or one file per item
//! whose objects / nodes are the parts — written in PartNet's release layout, so `fit-data
//! prepare`, `fit-eval` and the real-furniture scripts read it as they read PartNet.
//!
//! Input, under `--input DIR`:
//! - `DIR/ITEM/` a folder: one file whose objects (OBJ) or mesh nodes (glTF) are the parts, or
//!   several files, one part each (a file's objects merged);
//! - `DIR/ITEM.EXT` a file: its objects or nodes are the parts.
//!
//! The parts stay posed as assembled. Coordinates are turned to +Y up (`--up`) and metres
//! (`--unit`; glTF is Y-up and in metres by its specification, so neither applies to it).
//! Items that cannot be used are counted skips with the reason and the file: unreadable or
//! compressed files, degenerate or NaN meshes, oversized meshes (more than `max_faces`
//! triangles a part, or coordinates beyond what f32 normalises), too few or too many parts.

pub mod readers;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::axes::UpAxis;
use crate::mesh::TriMesh;
use crate::partnet::{Meta, Node};
use crate::{DataError, Result};
use readers::{EXTENSIONS, MeshFormat, read_parts};

/// Lengths in a file's unit, in metres.
pub fn unit_in_metres(unit: &str) -> Result<f64> {
    let m = match unit {
        "m" => 1.0,
        "dm" => 0.1,
        "cm" => 0.01,
        "mm" => 0.001,
        "in" => 0.0254,
        "ft" => 0.3048,
        other => other
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite() && *v > 0.0)
            .ok_or_else(|| {
                DataError::Invalid(format!(
                    "unknown unit '{other}' (m, dm, cm, mm, in, ft, or metres per file unit)"
                ))
            })?,
    };
    Ok(m)
}

/// Which split the imported items go to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImportSplit {
    /// Every item in `test` (real furniture to evaluate on, as the development set is).
    Test,
    /// A seeded 70/20/10 split by item name.
    Auto,
}

/// What `fit-data import` does.
#[derive(Debug, Clone)]
pub struct ImportOptions {
    /// The items: sub-folders or files.
    pub input: PathBuf,
    /// The category the items are written as (`chair`, `table`, `storage`, …).
    pub category: String,
    /// The PartNet-layout folder written.
    pub out: PathBuf,
    /// The files' up axis (not glTF's).
    pub up: UpAxis,
    /// Metres per file unit (not glTF's).
    pub metres_per_unit: f64,
    /// Items need more than this many parts (1: a single part is no assembly).
    pub min_parts_exclusive: usize,
    /// Items need at most this many parts.
    pub max_parts: usize,
    /// Parts need at most this many triangles.
    pub max_faces: usize,
    /// The split of the items.
    pub split: ImportSplit,
    /// Replace items already in `out`.
    pub force: bool,
}

impl ImportOptions {
    /// The defaults for `input`, `category` and `out`.
    pub fn new(input: &Path, category: &str, out: &Path) -> ImportOptions {
        ImportOptions {
            input: input.to_path_buf(),
            category: category.to_string(),
            out: out.to_path_buf(),
            up: UpAxis::Y,
            metres_per_unit: 1.0,
            min_parts_exclusive: 1,
            max_parts: crate::MAX_PARTS,
            max_faces: 1_000_000,
            split: ImportSplit::Test,
            force: false,
        }
    }
}

/// One skipped item.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImportSkip {
    /// The item.
    pub item: String,
    /// The reason's key: `unreadable`, `compressed`, `no_parts`, `too_few_parts`,
    /// `too_many_parts`, `degenerate`, `non_finite`, `oversized`.
    pub reason: String,
    /// One line naming the file and the problem.
    pub detail: String,
}

/// What an import did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportReport {
    /// The items written, with their part counts.
    pub items: Vec<(String, usize)>,
    /// The items skipped.
    pub skipped: Vec<ImportSkip>,
}

impl ImportReport {
    /// Skips by reason.
    pub fn skip_counts(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        for s in &self.skipped {
            *m.entry(s.reason.clone()).or_default() += 1;
        }
        m
    }
}

/// The files of one item: a folder's mesh files (sorted), or the file itself.
fn item_files(entry: &Path) -> Result<Vec<PathBuf>> {
    if entry.is_file() {
        return Ok(vec![entry.to_path_buf()]);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(entry)
        .map_err(|e| DataError::io(entry, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file() && MeshFormat::of(p).is_some())
        .collect();
    files.sort();
    Ok(files)
}

/// The parts of one item in the training frame (+Y up) and metres, or why it is skipped.
pub fn read_item(
    entry: &Path,
    opts: &ImportOptions,
) -> std::result::Result<Vec<(String, TriMesh)>, (String, String)> {
    let files = item_files(entry).map_err(|e| ("unreadable".to_string(), e.to_string()))?;
    if files.is_empty() {
        return Err((
            "no_parts".into(),
            format!("{}: no mesh files ({EXTENSIONS})", entry.display()),
        ));
    }
    let mut parts = Vec::new();
    for f in &files {
        let objects = read_parts(f).map_err(|e| {
            let key = if e.to_string().contains("compressed with") {
                "compressed"
            } else {
                "unreadable"
            };
            (key.to_string(), e.to_string())
        })?;
        let fixed = MeshFormat::of(f).is_some_and(MeshFormat::fixed_frame);
        let (up, scale) = if fixed {
            (UpAxis::Y, 1.0)
        } else {
            (opts.up, opts.metres_per_unit as f32)
        };
        let to_frame = |m: &TriMesh| {
            m.map_vertices(|p| {
                let q = up.to_training(p);
                [q[0] * scale, q[1] * scale, q[2] * scale]
            })
        };
        if files.len() == 1 {
            parts.extend(objects.iter().map(|(n, m)| (n.clone(), to_frame(m))));
        } else {
            let mut merged = TriMesh::default();
            for (_, m) in &objects {
                merged.append(m);
            }
            let name = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            parts.push((name, to_frame(&merged)));
        }
    }
    parts.retain(|(_, m)| !m.faces.is_empty() || !m.vertices.is_empty());
    for (name, m) in &parts {
        if m.faces.len() > opts.max_faces {
            return Err((
                "oversized".into(),
                format!(
                    "{}: part '{name}' has {} triangles (at most {}: reduce the mesh)",
                    entry.display(),
                    m.faces.len(),
                    opts.max_faces
                ),
            ));
        }
        if let Err(p) = m.validate() {
            let key = match p {
                crate::error::MeshProblem::NonFinite => "non_finite",
                crate::error::MeshProblem::TooLarge(_) => "oversized",
                _ => "degenerate",
            };
            return Err((
                key.into(),
                format!("{}: part '{name}': {p}", entry.display()),
            ));
        }
    }
    if parts.len() <= opts.min_parts_exclusive {
        return Err((
            "too_few_parts".into(),
            format!(
                "{}: {} part(s); an assembly needs more than {}",
                entry.display(),
                parts.len(),
                opts.min_parts_exclusive
            ),
        ));
    }
    if parts.len() > opts.max_parts {
        return Err((
            "too_many_parts".into(),
            format!(
                "{}: {} parts; at most {}",
                entry.display(),
                parts.len(),
                opts.max_parts
            ),
        ));
    }
    Ok(parts)
}

/// An item's folder name: its file or folder name without extension, characters other than
/// letters, digits, `-`, `_` and `.` as `_`.
pub fn item_id(entry: &Path) -> String {
    let name = if entry.is_file() {
        entry.file_stem()
    } else {
        entry.file_name()
    };
    name.map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes one item in PartNet's layout under `out/id/`: `objs/N.obj` a part, a flat
/// hierarchy (every leaf `part`, its text the part's name in the file) and `meta.json`.
fn write_item(out: &Path, id: &str, category: &str, parts: &[(String, TriMesh)]) -> Result<()> {
    let dir = out.join(id);
    let leaves: Vec<Node> = parts
        .iter()
        .enumerate()
        .map(|(i, (name, mesh))| {
            mesh.write_obj(&dir.join("objs").join(format!("{i}.obj")), name)?;
            Ok(Node {
                text: name.clone(),
                name: "part".into(),
                id: i as i64 + 1,
                objs: vec![i.to_string()],
                children: Vec::new(),
            })
        })
        .collect::<Result<_>>()?;
    let root = Node {
        text: crate::partnet::category_file_name(category),
        name: category.to_lowercase(),
        id: 0,
        objs: (0..parts.len()).map(|i| i.to_string()).collect(),
        children: leaves,
    };
    crate::io::write_json(&dir.join("result_after_merging.json"), &vec![root])?;
    let meta = Meta {
        model_cat: crate::partnet::category_file_name(category),
        anno_id: id.to_string(),
        model_id: None,
    };
    crate::io::write_json(&dir.join("meta.json"), &meta)
}

/// Runs an import: every item of `opts.input` read, checked and written, the split files
/// written last. Items already in `opts.out` are an error naming them unless `opts.force`.
pub fn import(opts: &ImportOptions) -> Result<ImportReport> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&opts.input)
        .map_err(|e| DataError::io(&opts.input, e))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir() || MeshFormat::of(p).is_some())
        .collect();
    entries.sort();
    if entries.is_empty() {
        return Err(DataError::Invalid(format!(
            "{}: no items (sub-folders or mesh files {EXTENSIONS})",
            opts.input.display()
        )));
    }
    if !opts.force {
        let taken: Vec<String> = entries
            .iter()
            .map(|e| item_id(e))
            .filter(|id| opts.out.join(id).exists())
            .collect();
        if !taken.is_empty() {
            return Err(DataError::Invalid(format!(
                "{}: already holds {} of these items ({}{}); pass --force to replace them",
                opts.out.display(),
                taken.len(),
                taken[..taken.len().min(3)].join(", "),
                if taken.len() > 3 { ", …" } else { "" }
            )));
        }
    }
    let mut report = ImportReport::default();
    let mut seen = std::collections::HashSet::new();
    for entry in &entries {
        let id = item_id(entry);
        if !seen.insert(id.clone()) {
            report.skipped.push(ImportSkip {
                item: id.clone(),
                reason: "duplicate_name".into(),
                detail: format!("{}: another item is also named '{id}'", entry.display()),
            });
            continue;
        }
        match read_item(entry, opts) {
            Ok(parts) => {
                write_item(&opts.out, &id, &opts.category, &parts)?;
                report.items.push((id, parts.len()));
            }
            Err((reason, detail)) => report.skipped.push(ImportSkip {
                item: id,
                reason,
                detail,
            }),
        }
    }
    let ids: Vec<String> = report.items.iter().map(|(id, _)| id.clone()).collect();
    let splits = match opts.split {
        ImportSplit::Test => [Vec::new(), Vec::new(), ids],
        ImportSplit::Auto => {
            use rand::SeedableRng;
            use rand::seq::SliceRandom;
            let mut shuffled = ids;
            shuffled.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
            let n = shuffled.len();
            let n_train = (n as f64 * 0.7).round() as usize;
            let n_val = ((n as f64 * 0.2).round() as usize).min(n - n_train);
            let test = shuffled.split_off(n_train + n_val);
            let val = shuffled.split_off(n_train);
            [shuffled, val, test]
        }
    };
    crate::partnet::write_splits(
        &opts.out.join("train_val_test_split"),
        &opts.category,
        &splits,
    )?;
    Ok(report)
}
