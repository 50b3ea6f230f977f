//! Binary glTF (`.glb`) output: each part a named node with its own mesh and a coloured
//! material, so Blender and other tools open a completion part by part. Written with the
//! `gltf` crate's JSON types and GLB container (the crate the readers use).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::Path;

use gltf::json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use crate::Result;
use crate::error::DataError;
use crate::mesh::TriMesh;

/// One part of a `.glb`: its name, its mesh and its colour (linear RGB, 0–1).
#[derive(Debug, Clone)]
pub struct GlbPart {
    /// The node's name.
    pub name: String,
    /// The mesh.
    pub mesh: TriMesh,
    /// Base colour.
    pub colour: [f32; 3],
}

impl GlbPart {
    /// A part whose colour is given in sRGB bytes (as web pages and pictures take it); glTF's
    /// base colour is linear, so it is converted (the sRGB transfer function, exactly).
    pub fn from_srgb(name: String, mesh: TriMesh, srgb: [u8; 3]) -> GlbPart {
        let colour = srgb.map(|v| {
            let v = f32::from(v) / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        });
        GlbPart { name, mesh, colour }
    }
}

fn pad4(bytes: &mut Vec<u8>) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(0);
    }
}

/// The `.glb` bytes of `parts` (positions as f32, indices as u32, one buffer).
pub fn glb_bytes(parts: &[GlbPart]) -> Result<Vec<u8>> {
    let mut root = json::Root::default();
    root.asset.generator = Some(format!("fit-rs {}", env!("CARGO_PKG_VERSION")));
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    for p in parts {
        let start = bin.len();
        for v in &p.mesh.vertices {
            for c in v {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
        let positions = (start, bin.len() - start);
        let start = bin.len();
        for f in &p.mesh.faces {
            for i in f {
                bin.extend_from_slice(&i.to_le_bytes());
            }
        }
        views.push((positions, (start, bin.len() - start)));
        pad4(&mut bin);
    }
    let buffer = root.push(json::Buffer {
        byte_length: USize64::from(bin.len()),
        extensions: Default::default(),
        extras: Default::default(),
        name: None,
        uri: None,
    });
    let mut nodes = Vec::new();
    for (p, ((pos_at, pos_len), (idx_at, idx_len))) in parts.iter().zip(views) {
        let view = |root: &mut json::Root, at: usize, len: usize, target| {
            root.push(json::buffer::View {
                buffer,
                byte_length: USize64::from(len),
                byte_offset: Some(USize64::from(at)),
                byte_stride: None,
                extensions: Default::default(),
                extras: Default::default(),
                name: None,
                target: Some(Valid(target)),
            })
        };
        let pos_view = view(
            &mut root,
            pos_at,
            pos_len,
            json::buffer::Target::ArrayBuffer,
        );
        let idx_view = view(
            &mut root,
            idx_at,
            idx_len,
            json::buffer::Target::ElementArrayBuffer,
        );
        let (lo, hi) = crate::geometry::bbox(&p.mesh.vertices);
        let accessor = |root: &mut json::Root, view, count, ty, component, bounds| {
            let (min, max) = match bounds {
                Some((lo, hi)) => (
                    Some(json::Value::from(Vec::from(lo))),
                    Some(json::Value::from(Vec::from(hi))),
                ),
                None => (None, None),
            };
            root.push(json::Accessor {
                buffer_view: Some(view),
                byte_offset: Some(USize64(0)),
                count: USize64::from(count),
                component_type: Valid(json::accessor::GenericComponentType(component)),
                extensions: Default::default(),
                extras: Default::default(),
                type_: Valid(ty),
                min,
                max,
                name: None,
                normalized: false,
                sparse: None,
            })
        };
        let positions = accessor(
            &mut root,
            pos_view,
            p.mesh.vertices.len(),
            json::accessor::Type::Vec3,
            json::accessor::ComponentType::F32,
            Some((lo, hi)),
        );
        let indices = accessor(
            &mut root,
            idx_view,
            3 * p.mesh.faces.len(),
            json::accessor::Type::Scalar,
            json::accessor::ComponentType::U32,
            None,
        );
        let [r, g, b] = p.colour;
        let material = root.push(json::Material {
            name: Some(p.name.clone()),
            double_sided: true,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([r, g, b, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.8),
                ..Default::default()
            },
            ..Default::default()
        });
        let mesh = root.push(json::Mesh {
            extensions: Default::default(),
            extras: Default::default(),
            name: Some(p.name.clone()),
            primitives: vec![json::mesh::Primitive {
                attributes: BTreeMap::from([(Valid(json::mesh::Semantic::Positions), positions)]),
                extensions: Default::default(),
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
        });
        nodes.push(root.push(json::Node {
            mesh: Some(mesh),
            name: Some(p.name.clone()),
            ..Default::default()
        }));
    }
    let scene = root.push(json::Scene {
        extensions: Default::default(),
        extras: Default::default(),
        name: None,
        nodes,
    });
    root.scene = Some(scene);
    let mut text = json::serialize::to_vec(&root)
        .map_err(|e| DataError::Invalid(format!("glTF JSON: {e}")))?;
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let length = 12 + 8 + text.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let glb = gltf::binary::Glb {
        header: gltf::binary::Header {
            magic: *b"glTF",
            version: 2,
            length: u32::try_from(length)
                .map_err(|_| DataError::Invalid("a .glb is limited to 4 GiB".into()))?,
        },
        json: Cow::Owned(text),
        bin: (!bin.is_empty()).then_some(Cow::Owned(bin)),
    };
    glb.to_vec()
        .map_err(|e| DataError::Invalid(format!("glTF binary: {e}")))
}

/// Writes `parts` to `path` as `.glb` (atomically).
pub fn write_glb(path: &Path, parts: &[GlbPart]) -> Result<()> {
    let bytes = glb_bytes(parts)?;
    crate::io::write_atomic(path, |w| w.write_all(&bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(x: f32) -> TriMesh {
        TriMesh {
            vertices: vec![[x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, 0.5]],
            faces: vec![[0, 1, 2]],
        }
    }

    #[test]
    fn srgb_bytes_become_linear_colours() {
        let p = GlbPart::from_srgb("p".into(), tri(0.0), [0, 255, 10]);
        // 10/255 = 0.0392 is on the linear segment: 0.0392 / 12.92.
        assert_eq!(p.colour[0], 0.0);
        assert!((p.colour[1] - 1.0).abs() < 1e-6);
        assert!((p.colour[2] - 10.0 / 255.0 / 12.92).abs() < 1e-7);
        // Mid grey, 128: ((128/255 + 0.055) / 1.055)^2.4 = 0.2158.
        let g = GlbPart::from_srgb("g".into(), tri(0.0), [128, 128, 128]);
        assert!((g.colour[0] - 0.2158605).abs() < 1e-5, "{}", g.colour[0]);
    }

    #[test]
    fn a_written_glb_reads_back_part_by_part() {
        let parts = vec![
            GlbPart {
                name: "seat".into(),
                mesh: tri(0.0),
                colour: [0.5, 0.5, 0.5],
            },
            GlbPart {
                name: "leg".into(),
                mesh: tri(2.0),
                colour: [0.9, 0.1, 0.3],
            },
        ];
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("c.glb");
        write_glb(&path, &parts).unwrap();
        let back = crate::import::readers::read_parts(&path).unwrap();
        assert_eq!(back.len(), 2);
        for (p, (name, mesh)) in parts.iter().zip(&back) {
            assert_eq!(&p.name, name);
            assert_eq!(mesh.vertices, p.mesh.vertices);
            assert_eq!(mesh.faces, p.mesh.faces);
        }
        let (doc, _, _) = gltf::import(&path).unwrap();
        let colours: Vec<[f32; 4]> = doc
            .materials()
            .map(|m| m.pbr_metallic_roughness().base_color_factor())
            .collect();
        assert_eq!(colours[1], [0.9, 0.1, 0.3, 1.0]);
    }
}
