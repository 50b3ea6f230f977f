//! Prepared data on disk: one `.npz` per shape and a `manifest.json` per split.
//!
//! ```text
//! PREP/<split>/manifest.json
//! PREP/<split>/<anno_id>.npz
//! ```
//!
//! Arrays of a shape with P parts and n points per part (the names and layout of DGL's
//! prepared PartNet data where it has them):
//!
//! | array | shape | dtype | meaning |
//! |---|---|---|---|
//! | `part_pcs` | (P, n, 3) | f32 | part points in the part's canonical (PCA) frame |
//! | `part_poses` | (P, 7) | f32 | `[tx,ty,tz,qw,qx,qy,qz]`, `R·p_canonical + t` = the part in the shape frame |
//! | `part_ids` | (P) | i64 | semantic class: index into the manifest's `classes` |
//! | `geo_part_ids` | (P) | i64 | geometric-equivalence class within the shape |
//! | `contact_points` | (P, P, 4) | f32 | `[flag, x, y, z]`, contact with part j in part i's frame |
//! | `sym_plane` | (4) | f32 | `[nx, ny, nz, d]`, mirror plane `n·x + d = 0` of the shape |
//! | `normalisation` | (4) | f32 | `[cx, cy, cz, s]`: shape frame = (original − c) / s |

use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use ndarray::{Array, Array1, Array2, Array3, Dimension};
use ndarray_npy::{NpzReader, NpzWriter};
use serde::{Deserialize, Serialize};

use crate::geometry::{Point, Pose};
use crate::partnet::Split;
use crate::{DataError, Result};

/// One prepared shape, in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedShape {
    /// Annotation id (file stem).
    pub id: String,
    /// Points per part, in each part's canonical frame.
    pub part_pcs: Vec<Vec<Point>>,
    /// Ground-truth poses.
    pub part_poses: Vec<Pose>,
    /// Semantic class per part (index into the manifest's vocabulary).
    pub part_ids: Vec<i64>,
    /// Geometric-equivalence class per part.
    pub geo_part_ids: Vec<i64>,
    /// `P × P × 4` contact points, row-major.
    pub contact_points: Vec<f32>,
    /// Mirror-symmetry plane `[nx, ny, nz, d]`.
    pub sym_plane: [f32; 4],
    /// `[cx, cy, cz, scale]` of the shape normalisation.
    pub normalisation: [f32; 4],
}

impl PreparedShape {
    /// Number of parts.
    pub fn num_parts(&self) -> usize {
        self.part_pcs.len()
    }

    /// Points per part.
    pub fn points_per_part(&self) -> usize {
        self.part_pcs.first().map_or(0, Vec::len)
    }

    /// Part `i`'s points at its ground-truth pose (shape frame).
    pub fn posed_part(&self, i: usize) -> Vec<Point> {
        self.part_poses[i].apply(&self.part_pcs[i])
    }

    /// Contact entry `[flag, x, y, z]` of parts (i, j).
    pub fn contact(&self, i: usize, j: usize) -> [f32; 4] {
        let o = (i * self.num_parts() + j) * 4;
        [
            self.contact_points[o],
            self.contact_points[o + 1],
            self.contact_points[o + 2],
            self.contact_points[o + 3],
        ]
    }

    /// Writes the shape as an `.npz`, atomically.
    pub fn write_npz(&self, path: &Path) -> Result<()> {
        let (p, n) = (self.num_parts(), self.points_per_part());
        let pcs = Array3::from_shape_vec(
            (p, n, 3),
            self.part_pcs.iter().flatten().flatten().copied().collect(),
        )
        .map_err(|e| DataError::prepared(path, e))?;
        let poses = Array2::from_shape_vec(
            (p, 7),
            self.part_poses.iter().flat_map(|q| q.to_array()).collect(),
        )
        .map_err(|e| DataError::prepared(path, e))?;
        let contacts = Array3::from_shape_vec((p, p, 4), self.contact_points.clone())
            .map_err(|e| DataError::prepared(path, e))?;
        let to_io = |e: ndarray_npy::WriteNpzError| std::io::Error::other(e.to_string());
        crate::io::write_atomic(path, |w| {
            let mut npz = NpzWriter::new(std::io::Cursor::new(Vec::new()));
            npz.add_array("part_pcs", &pcs).map_err(to_io)?;
            npz.add_array("part_poses", &poses).map_err(to_io)?;
            npz.add_array("part_ids", &Array1::from(self.part_ids.clone()))
                .map_err(to_io)?;
            npz.add_array("geo_part_ids", &Array1::from(self.geo_part_ids.clone()))
                .map_err(to_io)?;
            npz.add_array("contact_points", &contacts).map_err(to_io)?;
            npz.add_array("sym_plane", &Array1::from(self.sym_plane.to_vec()))
                .map_err(to_io)?;
            npz.add_array("normalisation", &Array1::from(self.normalisation.to_vec()))
                .map_err(to_io)?;
            let bytes = npz.finish().map_err(to_io)?.into_inner();
            w.write_all(&bytes)
        })
    }

    /// Reads an `.npz` written by [`PreparedShape::write_npz`] (or by the DGL converter script),
    /// checking that every array is present with consistent shapes and finite values.
    pub fn read_npz(path: &Path) -> Result<PreparedShape> {
        let file = File::open(path).map_err(|e| DataError::io(path, e))?;
        let bad = |m: String| DataError::prepared(path, m);
        let mut npz = NpzReader::new(file).map_err(|e| bad(format!("not an npz archive: {e}")))?;
        let pcs: Array3<f32> = array(&mut npz, "part_pcs", path)?;
        let poses: Array2<f32> = array(&mut npz, "part_poses", path)?;
        let part_ids: Array1<i64> = array(&mut npz, "part_ids", path)?;
        let geo: Array1<i64> = array(&mut npz, "geo_part_ids", path)?;
        let contacts: Array3<f32> = array(&mut npz, "contact_points", path)?;
        let sym: Array1<f32> = array(&mut npz, "sym_plane", path)?;
        // Optional: the DGL converter has no normalisation to record.
        let norm: Array1<f32> = npz
            .by_name("normalisation")
            .unwrap_or_else(|_| Array1::from(vec![0.0, 0.0, 0.0, 1.0]));
        let (p, n, three) = pcs.dim();
        if three != 3 || p == 0 || n == 0 {
            return Err(bad(format!(
                "part_pcs has shape {:?}, expected (P>0, n>0, 3)",
                pcs.dim()
            )));
        }
        if poses.dim() != (p, 7)
            || part_ids.len() != p
            || geo.len() != p
            || contacts.dim() != (p, p, 4)
            || sym.len() != 4
            || norm.len() != 4
        {
            return Err(bad(format!(
                "inconsistent shapes: part_pcs {:?}, part_poses {:?}, part_ids {}, geo_part_ids {}, contact_points {:?}, sym_plane {}",
                pcs.dim(),
                poses.dim(),
                part_ids.len(),
                geo.len(),
                contacts.dim(),
                sym.len()
            )));
        }
        if pcs
            .iter()
            .chain(poses.iter())
            .chain(contacts.iter())
            .chain(sym.iter())
            .any(|x| !x.is_finite())
        {
            return Err(bad("contains NaN or infinite values".into()));
        }
        let part_pcs = (0..p)
            .map(|i| {
                (0..n)
                    .map(|j| [pcs[[i, j, 0]], pcs[[i, j, 1]], pcs[[i, j, 2]]])
                    .collect()
            })
            .collect();
        let part_poses = (0..p)
            .map(|i| Pose::from_array(poses.row(i).as_slice().expect("standard layout")))
            .collect();
        let id = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Ok(PreparedShape {
            id,
            part_pcs,
            part_poses,
            part_ids: part_ids.to_vec(),
            geo_part_ids: geo.to_vec(),
            contact_points: contacts.iter().copied().collect(),
            sym_plane: [sym[0], sym[1], sym[2], sym[3]],
            normalisation: [norm[0], norm[1], norm[2], norm[3]],
        })
    }
}

/// The array `name` of an npz archive, or an error naming the file and the array.
fn array<A: ndarray_npy::ReadableElement, D: Dimension>(
    npz: &mut NpzReader<File>,
    name: &str,
    path: &Path,
) -> Result<Array<A, D>> {
    npz.by_name(name)
        .map_err(|e| DataError::prepared(path, format!("array {name}: {e}")))
}

/// One shape's line in a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestShape {
    /// Annotation id.
    pub id: String,
    /// File name of the `.npz`, relative to the manifest.
    pub file: String,
    /// Number of parts.
    pub num_parts: usize,
    /// Semantic label of each part.
    pub labels: Vec<String>,
    /// Chamfer residual of the shape's symmetry plane.
    pub sym_residual: f64,
    /// Content hash of the shape's inputs (hierarchy JSON and every mesh it names, see
    /// [`crate::prepare::source_fingerprint`]); a shape is reused only when it matches. 0 in
    /// manifests written before the fingerprint existed, which never match.
    #[serde(default)]
    pub source: u64,
}

/// A shape that was left out, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SkippedShape {
    /// Annotation id.
    pub id: String,
    /// Reason key (see [`crate::prepare::SkipReason`]).
    pub reason: String,
    /// One-line detail naming the file and the problem.
    pub detail: String,
}

/// The settings that produced a prepared split; a rerun with other settings recomputes shapes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrepareSettings {
    /// Points per part after FPS.
    pub points_per_part: usize,
    /// Dense surface samples per part before FPS.
    pub dense_points: usize,
    /// Shapes need more than this many parts.
    pub min_parts_exclusive: usize,
    /// Shapes need at most this many parts.
    pub max_parts: usize,
    /// Contact threshold (normalised units).
    pub contact_threshold: f32,
    /// Relative tolerance on canonical extents of the geometric-equivalence test.
    pub equivalence_tolerance: f32,
    /// Bound on the scale-free canonical Chamfer of the geometric-equivalence test
    /// ([`crate::relations::geometric_classes`]); absent from version-1 manifests, which
    /// read as such and are then refused by their version.
    #[serde(default)]
    pub equivalence_chamfer: f32,
    /// Seed of the sampling.
    pub seed: u64,
}

/// `manifest.json` of one split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`crate::FORMAT_VERSION`] of the writer.
    pub format_version: u32,
    /// Category, lower case.
    pub category: String,
    /// The split.
    pub split: Split,
    /// Semantic class vocabulary; `part_ids` index into it. Shared by all splits of a category.
    pub classes: Vec<String>,
    /// How the shapes were normalised (documentation for readers of the files).
    pub normalisation: String,
    /// Settings of the run.
    pub settings: PrepareSettings,
    /// Kept shapes in dataset order.
    pub shapes: Vec<ManifestShape>,
    /// Skipped shapes by reason.
    pub skip_counts: BTreeMap<String, usize>,
    /// Every skipped shape with its reason.
    pub skipped: Vec<SkippedShape>,
}

impl Manifest {
    /// Path of the manifest of `split` under `prep`.
    pub fn path(prep: &Path, split: Split) -> PathBuf {
        prep.join(split.name()).join("manifest.json")
    }

    /// Reads the manifest of `split` under `prep`, checking the format version.
    pub fn read(prep: &Path, split: Split) -> Result<Manifest> {
        let path = Self::path(prep, split);
        let m: Manifest = crate::io::read_json(&path)?;
        if m.format_version != crate::FORMAT_VERSION {
            return Err(DataError::prepared(
                &path,
                format!(
                    "format version {} is not the supported {} (prepare the data again)",
                    m.format_version,
                    crate::FORMAT_VERSION
                ),
            ));
        }
        Ok(m)
    }
}

/// A loaded split: its manifest and all its shapes.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The manifest.
    pub manifest: Manifest,
    /// The shapes, in manifest order.
    pub shapes: Vec<PreparedShape>,
}

impl Dataset {
    /// Loads every shape of `split` under `prep` (in parallel).
    pub fn load(prep: &Path, split: Split) -> Result<Dataset> {
        use rayon::prelude::*;
        let manifest = Manifest::read(prep, split)?;
        let dir = prep.join(split.name());
        let shapes = manifest
            .shapes
            .par_iter()
            .map(|s| {
                let path = dir.join(&s.file);
                let shape = PreparedShape::read_npz(&path)?;
                if shape.num_parts() != s.num_parts {
                    return Err(DataError::prepared(
                        &path,
                        format!(
                            "has {} parts, the manifest says {}",
                            shape.num_parts(),
                            s.num_parts
                        ),
                    ));
                }
                if shape.points_per_part() != manifest.settings.points_per_part {
                    return Err(DataError::prepared(
                        &path,
                        format!(
                            "has {} points per part, the manifest says {}",
                            shape.points_per_part(),
                            manifest.settings.points_per_part
                        ),
                    ));
                }
                Ok(PreparedShape {
                    id: s.id.clone(),
                    ..shape
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Dataset { manifest, shapes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn tiny_shape() -> PreparedShape {
        PreparedShape {
            id: "s1".into(),
            part_pcs: vec![
                vec![[0.0, 0.1, 0.2], [0.3, 0.4, 0.5]],
                vec![[1.0, 1.1, 1.2], [1.3, 1.4, 1.5]],
            ],
            part_poses: vec![
                Pose::IDENTITY,
                Pose {
                    t: [0.5, 0.0, 0.0],
                    q: [0.0, 1.0, 0.0, 0.0],
                },
            ],
            part_ids: vec![3, 4],
            geo_part_ids: vec![0, 1],
            contact_points: (0..16).map(|i| i as f32).collect(),
            sym_plane: [1.0, 0.0, 0.0, 0.0],
            normalisation: [0.1, 0.2, 0.3, 2.0],
        }
    }

    #[test]
    fn npz_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s1.npz");
        let s = tiny_shape();
        s.write_npz(&path).unwrap();
        assert_eq!(PreparedShape::read_npz(&path).unwrap(), s);
        assert_eq!(s.contact(1, 0), [8.0, 9.0, 10.0, 11.0]);
        // No temp files left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn bad_npz_names_the_file_and_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.npz");
        std::fs::write(&path, b"not a zip").unwrap();
        let err = PreparedShape::read_npz(&path).unwrap_err().to_string();
        assert!(err.contains("broken.npz") && err.contains("npz"), "{err}");
        let mut s = tiny_shape();
        s.part_poses[0].t[0] = f32::NAN;
        let nan = dir.path().join("nan.npz");
        s.write_npz(&nan).unwrap();
        let err = PreparedShape::read_npz(&nan).unwrap_err().to_string();
        assert!(err.contains("nan.npz") && err.contains("NaN"), "{err}");
    }
}
