//! Triangle meshes: OBJ reading through `tobj`, validation, OBJ writing.

use std::path::Path;

use crate::error::MeshProblem;
use crate::geometry::Point;
use crate::{DataError, Result};

/// A triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub vertices: Vec<Point>,
    /// Triangles as vertex indices.
    pub faces: Vec<[u32; 3]>,
}

impl TriMesh {
    /// Appends another mesh (used to merge the several `objs` of one PartNet leaf).
    pub fn append(&mut self, other: &TriMesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.faces.extend(
            other
                .faces
                .iter()
                .map(|f| [f[0] + base, f[1] + base, f[2] + base]),
        );
    }

    /// Maps every vertex through `f`.
    pub fn map_vertices(&self, f: impl Fn(&Point) -> Point) -> TriMesh {
        TriMesh {
            vertices: self.vertices.iter().map(f).collect(),
            faces: self.faces.clone(),
        }
    }

    /// Area of each triangle.
    pub fn face_areas(&self) -> Vec<f64> {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| crate::geometry::to_vec(&self.vertices[i as usize]));
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .collect()
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.face_areas().iter().sum()
    }

    /// Checks that the mesh can be sampled: it has faces, finite coordinates, valid indices and
    /// a positive surface area.
    pub fn validate(&self) -> std::result::Result<(), MeshProblem> {
        if self.vertices.is_empty() || self.faces.is_empty() {
            return Err(MeshProblem::Empty);
        }
        if self.vertices.iter().flatten().any(|c| !c.is_finite()) {
            return Err(MeshProblem::NonFinite);
        }
        let n = self.vertices.len() as u32;
        if let Some(&bad) = self.faces.iter().flatten().find(|&&i| i >= n) {
            return Err(MeshProblem::BadIndex(bad));
        }
        // Relative to the bounding box, so that a millimetre-scale mesh is not called degenerate.
        let (lo, hi) = crate::geometry::bbox(&self.vertices);
        if (0..3).any(|a| !(hi[a] - lo[a]).is_finite()) {
            let largest = self
                .vertices
                .iter()
                .flatten()
                .fold(0.0f32, |m, c| m.max(c.abs()));
            return Err(MeshProblem::TooLarge(format!("{largest:e}")));
        }
        let diag2: f64 = (0..3).map(|a| ((hi[a] - lo[a]) as f64).powi(2)).sum();
        let area = self.area();
        if area.is_nan() || area <= 1e-12 * diag2.max(1e-30) {
            return Err(MeshProblem::Degenerate);
        }
        Ok(())
    }

    /// Writes the mesh as a Wavefront OBJ (one object named `name`), atomically.
    pub fn write_obj(&self, path: &Path, name: &str) -> Result<()> {
        write_obj_objects(path, &[(name.to_string(), self.clone())])
    }
}

/// Writes several named meshes into one OBJ file (one `o` block each), atomically.
pub fn write_obj_objects(path: &Path, objects: &[(String, TriMesh)]) -> Result<()> {
    crate::io::write_atomic(path, |w| {
        let mut base = 1u32;
        for (name, m) in objects {
            writeln!(w, "o {name}")?;
            for v in &m.vertices {
                writeln!(w, "v {} {} {}", v[0], v[1], v[2])?;
            }
            for f in &m.faces {
                writeln!(w, "f {} {} {}", f[0] + base, f[1] + base, f[2] + base)?;
            }
            base += m.vertices.len() as u32;
        }
        Ok(())
    })
}

fn load_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    }
}

/// Reads an OBJ file as one mesh (all objects and groups merged). Does not validate.
pub fn load_obj(path: &Path) -> Result<TriMesh> {
    let mut merged = TriMesh::default();
    for (_, m) in load_obj_objects(path)? {
        merged.append(&m);
    }
    Ok(merged)
}

/// Reads an OBJ file as its named objects / groups (`o` or `g`), in file order. Does not validate.
pub fn load_obj_objects(path: &Path) -> Result<Vec<(String, TriMesh)>> {
    if !path.is_file() {
        return Err(DataError::mesh(path, MeshProblem::Missing));
    }
    // Materials are irrelevant here; a missing .mtl must not fail the load.
    let (models, _materials) = tobj::load_obj(path, &load_options())
        .map_err(|e| DataError::mesh(path, MeshProblem::Unreadable(e.to_string())))?;
    Ok(models
        .into_iter()
        .map(|m| {
            let mesh = &m.mesh;
            let vertices = mesh
                .positions
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            let faces = mesh
                .indices
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            (m.name, TriMesh { vertices, faces })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_triangle() -> TriMesh {
        TriMesh {
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            faces: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn area_and_validation() {
        let t = unit_triangle();
        assert!((t.area() - 0.5).abs() < 1e-12);
        assert_eq!(t.validate(), Ok(()));
        assert_eq!(TriMesh::default().validate(), Err(MeshProblem::Empty));
        let mut nan = unit_triangle();
        nan.vertices[1][2] = f32::NAN;
        assert_eq!(nan.validate(), Err(MeshProblem::NonFinite));
        let mut flat = unit_triangle();
        flat.vertices[2] = [2.0, 0.0, 0.0];
        assert_eq!(flat.validate(), Err(MeshProblem::Degenerate));
        let mut bad = unit_triangle();
        bad.faces[0][2] = 7;
        assert_eq!(bad.validate(), Err(MeshProblem::BadIndex(7)));
    }

    #[test]
    fn obj_round_trip_keeps_objects() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("two.obj");
        let mut shifted = unit_triangle();
        shifted.vertices.iter_mut().for_each(|v| v[2] += 1.0);
        write_obj_objects(
            &path,
            &[("a".into(), unit_triangle()), ("b".into(), shifted.clone())],
        )
        .unwrap();
        let objs = load_obj_objects(&path).unwrap();
        assert_eq!(objs.len(), 2);
        assert_eq!(objs[0].0, "a");
        assert_eq!(objs[1].1, shifted);
        assert_eq!(load_obj(&path).unwrap().faces.len(), 2);
    }

    #[test]
    fn missing_and_garbage_files_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.obj");
        let err = load_obj(&missing).unwrap_err().to_string();
        assert!(err.contains("nope.obj") && err.contains("missing"), "{err}");
        let garbage = dir.path().join("garbage.obj");
        std::fs::write(&garbage, "v 1 2\nf 1 2 3\n").unwrap();
        let err = load_obj(&garbage).unwrap_err().to_string();
        assert!(err.contains("garbage.obj"), "{err}");
    }
}
