//! Mesh files as parts: OBJ (`tobj`), STL ASCII and binary (`stl_io`), PLY ASCII and binary
//! (`ply-rs-bw`) and glTF / GLB (`gltf`). One reader for `fit-data import` and `fit-complete`.
//!
//! - **OBJ**: each object or group is a part.
//! - **STL**, **PLY**: the file is one part (named by the file).
//! - **glTF / GLB**: each node that has a mesh is a part, at its world transform (the node
//!   hierarchy's matrices or TRS composed), so a mesh instanced by several nodes gives several
//!   parts; the primitives of a mesh (triangles, strips and fans) are one part. Draco- and
//!   meshopt-compressed files are refused with the extension named. glTF is Y-up and in metres
//!   by its specification.
//!
//! Coordinates are returned as the file has them: the caller turns them to +Y up and metres.

use std::path::Path;

use crate::mesh::TriMesh;
use crate::{DataError, Result};

/// The mesh formats the readers know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// STL, ASCII or binary.
    Stl,
    /// PLY, ASCII or binary.
    Ply,
    /// glTF 2.0, `.gltf` (JSON with external or embedded buffers) or `.glb`.
    Gltf,
}

impl MeshFormat {
    /// The format of a file, by its extension (any case); `None` for other files.
    pub fn of(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_string_lossy().to_lowercase();
        match ext.as_str() {
            "obj" => Some(MeshFormat::Obj),
            "stl" => Some(MeshFormat::Stl),
            "ply" => Some(MeshFormat::Ply),
            "gltf" | "glb" => Some(MeshFormat::Gltf),
            _ => None,
        }
    }

    /// Whether the format fixes its frame: glTF is Y-up and in metres, whatever `--up` and
    /// `--unit` say.
    pub fn fixed_frame(self) -> bool {
        self == MeshFormat::Gltf
    }
}

/// The file extensions the readers know, for messages.
pub const EXTENSIONS: &str = ".obj, .stl, .ply, .gltf, .glb";

fn format_error(path: &Path, message: impl Into<String>) -> DataError {
    DataError::Format {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The parts of one mesh file, `(name, mesh)` in file order, in the file's own coordinates.
pub fn read_parts(path: &Path) -> Result<Vec<(String, TriMesh)>> {
    if !path.is_file() {
        return Err(DataError::mesh(path, crate::error::MeshProblem::Missing));
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match MeshFormat::of(path) {
        Some(MeshFormat::Obj) => crate::mesh::load_obj_objects(path),
        Some(MeshFormat::Stl) => Ok(vec![(stem, read_stl(path)?)]),
        Some(MeshFormat::Ply) => Ok(vec![(stem, read_ply(path)?)]),
        Some(MeshFormat::Gltf) => read_gltf(path),
        None => Err(format_error(
            path,
            format!("not a mesh file this project reads ({EXTENSIONS})"),
        )),
    }
}

fn read_stl(path: &Path) -> Result<TriMesh> {
    let mut f = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
    let m = stl_io::read_stl(&mut f)
        .map_err(|e| format_error(path, format!("cannot parse STL: {e}")))?;
    let vertices = m.vertices.iter().map(|v| v.0).collect();
    let faces = m
        .faces
        .iter()
        .map(|t| t.vertices.map(|i| i as u32))
        .collect();
    Ok(TriMesh { vertices, faces })
}

fn read_ply(path: &Path) -> Result<TriMesh> {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    let f = std::fs::File::open(path).map_err(|e| DataError::io(path, e))?;
    let mut reader = std::io::BufReader::new(f);
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| format_error(path, format!("cannot parse PLY: {e}")))?;
    let scalar = |p: Option<&Property>| -> Option<f32> {
        Some(match p? {
            Property::Float(x) => *x,
            Property::Double(x) => *x as f32,
            Property::Char(x) => *x as f32,
            Property::UChar(x) => *x as f32,
            Property::Short(x) => *x as f32,
            Property::UShort(x) => *x as f32,
            Property::Int(x) => *x as f32,
            Property::UInt(x) => *x as f32,
            _ => return None,
        })
    };
    let list = |p: Option<&Property>| -> Option<Vec<i64>> {
        Some(match p? {
            Property::ListChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUChar(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUShort(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListInt(v) => v.iter().map(|&x| x as i64).collect(),
            Property::ListUInt(v) => v.iter().map(|&x| x as i64).collect(),
            _ => return None,
        })
    };
    let empty = Vec::new();
    let verts = ply.payload.get("vertex").unwrap_or(&empty);
    let mut vertices = Vec::with_capacity(verts.len());
    for (i, v) in verts.iter().enumerate() {
        match (scalar(v.get("x")), scalar(v.get("y")), scalar(v.get("z"))) {
            (Some(x), Some(y), Some(z)) => vertices.push([x, y, z]),
            _ => {
                return Err(format_error(
                    path,
                    format!("PLY vertex {i} has no numeric x, y, z"),
                ));
            }
        }
    }
    let mut faces = Vec::new();
    for (i, f) in ply.payload.get("face").unwrap_or(&empty).iter().enumerate() {
        let idx =
            list(f.get("vertex_indices").or_else(|| f.get("vertex_index"))).ok_or_else(|| {
                format_error(path, format!("PLY face {i} has no vertex_indices list"))
            })?;
        if idx.iter().any(|&k| k < 0 || k as usize >= vertices.len()) {
            return Err(format_error(
                path,
                format!("PLY face {i} refers to a vertex that does not exist"),
            ));
        }
        // Polygons as fans.
        for k in 1..idx.len().saturating_sub(1) {
            faces.push([idx[0] as u32, idx[k] as u32, idx[k + 1] as u32]);
        }
    }
    Ok(TriMesh { vertices, faces })
}

/// glTF extensions that compress geometry, which these readers do not decode.
const COMPRESSION: [&str; 3] = [
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
];

fn read_gltf(path: &Path) -> Result<Vec<(String, TriMesh)>> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    let doc = gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|e| format_error(path, format!("cannot parse glTF: {e}")))?;
    for ext in doc.extensions_used().chain(doc.extensions_required()) {
        if COMPRESSION.contains(&ext) {
            return Err(format_error(
                path,
                format!(
                    "compressed with {ext}, which this project does not decode: write it \
                     uncompressed (e.g. `gltf-transform copy IN OUT` or Blender's export without \
                     compression)"
                ),
            ));
        }
    }
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| format_error(path, format!("invalid glTF: {e}")))?;
    let buffers = gltf::import_buffers(&document, path.parent(), blob)
        .map_err(|e| format_error(path, format!("cannot load the glTF's buffers: {e}")))?;
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| format_error(path, "glTF without a scene"))?;
    let mut parts = Vec::new();
    let identity = nalgebra::Matrix4::<f64>::identity();
    for node in scene.nodes() {
        collect_nodes(path, &node, &identity, &buffers, &mut parts)?;
    }
    if parts.is_empty() {
        return Err(format_error(path, "glTF scene has no mesh"));
    }
    Ok(parts)
}

fn collect_nodes(
    path: &Path,
    node: &gltf::Node,
    parent: &nalgebra::Matrix4<f64>,
    buffers: &[gltf::buffer::Data],
    out: &mut Vec<(String, TriMesh)>,
) -> Result<()> {
    let local = node.transform().matrix();
    let m = nalgebra::Matrix4::<f64>::from_fn(|r, c| local[c][r] as f64);
    let world = parent * m;
    if let Some(mesh) = node.mesh() {
        let mut tri = TriMesh::default();
        for prim in mesh.primitives() {
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let local_pts: Vec<[f32; 3]> = positions.collect();
            let n = local_pts.len() as u32;
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n).collect(),
            };
            let faces: Vec<[u32; 3]> = match prim.mode() {
                gltf::mesh::Mode::Triangles => indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect(),
                gltf::mesh::Mode::TriangleStrip => (2..indices.len())
                    .map(|k| {
                        if k.is_multiple_of(2) {
                            [indices[k - 2], indices[k - 1], indices[k]]
                        } else {
                            [indices[k - 1], indices[k - 2], indices[k]]
                        }
                    })
                    .collect(),
                gltf::mesh::Mode::TriangleFan => (2..indices.len())
                    .map(|k| [indices[0], indices[k - 1], indices[k]])
                    .collect(),
                // Points and lines have no surface.
                _ => continue,
            };
            if faces.iter().flatten().any(|&i| i >= n) {
                return Err(format_error(
                    path,
                    format!(
                        "glTF mesh '{}' has an index out of range",
                        mesh.name().unwrap_or("")
                    ),
                ));
            }
            let pts = local_pts
                .iter()
                .map(|p| {
                    let v =
                        world * nalgebra::Vector4::new(p[0] as f64, p[1] as f64, p[2] as f64, 1.0);
                    [v.x as f32, v.y as f32, v.z as f32]
                })
                .collect();
            tri.append(&TriMesh {
                vertices: pts,
                faces,
            });
        }
        let name = node
            .name()
            .or(mesh.name())
            .map(str::to_string)
            .unwrap_or_else(|| format!("node{}", node.index()));
        out.push((name, tri));
    }
    for child in node.children() {
        collect_nodes(path, &child, &world, buffers, out)?;
    }
    Ok(())
}
