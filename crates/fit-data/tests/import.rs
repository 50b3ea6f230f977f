//! `fit-data import` and its readers: every format from fixtures the tests write (OBJ, STL
//! ASCII and binary, PLY ASCII and binary, glTF and GLB with node transforms, instancing and
//! several primitives), the up axis and unit, and every bad item a counted skip naming its file.

use std::path::Path;

use fit_data::import::readers::read_parts;
use fit_data::import::{ImportOptions, import};
use fit_data::mesh::TriMesh;
use fit_data::synth::primitives::{at, cuboid};

/// A box of half extents `h` at `c`.
fn boxed(h: [f64; 3], c: [f64; 3]) -> TriMesh {
    at(cuboid(h), c)
}

/// A small table: a top and four legs, in metres, +Y up.
fn table_parts() -> Vec<(String, TriMesh)> {
    let mut parts = vec![("top".to_string(), boxed([0.4, 0.02, 0.3], [0.0, 0.72, 0.0]))];
    for (i, (x, z)) in [(-0.35, -0.25), (0.35, -0.25), (-0.35, 0.25), (0.35, 0.25)]
        .iter()
        .enumerate()
    {
        parts.push((format!("leg{i}"), boxed([0.02, 0.35, 0.02], [*x, 0.35, *z])));
    }
    parts
}

fn write_stl_binary(path: &Path, m: &TriMesh) {
    let tris: Vec<stl_io::Triangle> = m
        .faces
        .iter()
        .map(|f| stl_io::Triangle {
            normal: stl_io::Normal::new([0.0, 0.0, 0.0]),
            vertices: f.map(|i| stl_io::Vertex::new(m.vertices[i as usize])),
        })
        .collect();
    let mut file = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut file, tris.iter()).unwrap();
}

fn write_stl_ascii(path: &Path, m: &TriMesh) {
    let mut s = String::from("solid part\n");
    for f in &m.faces {
        s.push_str(" facet normal 0 0 0\n  outer loop\n");
        for &i in f {
            let v = m.vertices[i as usize];
            s.push_str(&format!("   vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        s.push_str("  endloop\n endfacet\n");
    }
    s.push_str("endsolid part\n");
    std::fs::write(path, s).unwrap();
}

fn ply_header(format: &str, m: &TriMesh) -> String {
    format!(
        "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.faces.len()
    )
}

fn write_ply_ascii(path: &Path, m: &TriMesh) {
    let mut s = ply_header("ascii", m);
    for v in &m.vertices {
        s.push_str(&format!("{} {} {}\n", v[0], v[1], v[2]));
    }
    for f in &m.faces {
        s.push_str(&format!("3 {} {} {}\n", f[0], f[1], f[2]));
    }
    std::fs::write(path, s).unwrap();
}

fn write_ply_binary(path: &Path, m: &TriMesh) {
    let mut b = ply_header("binary_little_endian", m).into_bytes();
    for v in &m.vertices {
        for c in v {
            b.extend(c.to_le_bytes());
        }
    }
    for f in &m.faces {
        b.push(3);
        for &i in f {
            b.extend((i as i32).to_le_bytes());
        }
    }
    std::fs::write(path, b).unwrap();
}

/// A GLB: one box mesh instanced by two translated nodes (legs), and a mesh of two primitives
/// (two boxes) under a parent node with a matrix and a child node turned by a quaternion.
fn write_glb(path: &Path, extensions: &[&str]) {
    let unit = cuboid([0.5, 0.5, 0.5]);
    let pos: Vec<f32> = unit.vertices.iter().flatten().copied().collect();
    let idx: Vec<u32> = unit.faces.iter().flatten().copied().collect();
    let mut bin = Vec::new();
    pos.iter().for_each(|x| bin.extend(x.to_le_bytes()));
    idx.iter().for_each(|x| bin.extend(x.to_le_bytes()));
    // A quarter turn about z: (x, y, z, w) = (0, 0, √½, √½).
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "extensionsUsed": extensions,
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2]}],
        "nodes": [
            {"name": "leg_a", "mesh": 0, "translation": [-1.0, 0.0, 0.0]},
            {"name": "leg_b", "mesh": 0, "translation": [1.0, 0.0, 0.0]},
            {"name": "frame", "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,2,0,1], "children": [3]},
            {"name": "top", "mesh": 1, "rotation": [0.0, 0.0, h, h]}
        ],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]},
            {"primitives": [
                {"attributes": {"POSITION": 0}, "indices": 1},
                {"attributes": {"POSITION": 0}, "indices": 1, "mode": 4}
            ]}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": pos.len() / 3, "type": "VEC3",
             "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
            {"bufferView": 1, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos.len() * 4},
            {"buffer": 0, "byteOffset": pos.len() * 4, "byteLength": idx.len() * 4}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    let mut j = serde_json::to_vec(&json).unwrap();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend(0x4654_6C67u32.to_le_bytes());
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(0x4E4F_534Au32.to_le_bytes());
    out.extend(j);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(0x004E_4942u32.to_le_bytes());
    out.extend(bin);
    std::fs::write(path, out).unwrap();
}

fn bbox(m: &TriMesh) -> ([f32; 3], [f32; 3]) {
    fit_data::geometry::bbox(&m.vertices)
}

fn close(a: [f32; 3], b: [f32; 3]) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() < 1e-4)
}

#[test]
fn every_format_reads_its_parts_posed() {
    let tmp = tempfile::tempdir().unwrap();
    let leg = boxed([0.02, 0.35, 0.02], [0.35, 0.35, 0.25]);
    let want = bbox(&leg);
    let d = tmp.path();
    write_stl_binary(&d.join("b.stl"), &leg);
    write_stl_ascii(&d.join("a.stl"), &leg);
    write_ply_ascii(&d.join("a.ply"), &leg);
    write_ply_binary(&d.join("b.ply"), &leg);
    for f in ["b.stl", "a.stl", "a.ply", "b.ply"] {
        let parts = read_parts(&d.join(f)).unwrap();
        assert_eq!(parts.len(), 1, "{f}");
        assert_eq!(parts[0].1.faces.len(), 12, "{f}");
        let got = bbox(&parts[0].1);
        assert!(
            close(got.0, want.0) && close(got.1, want.1),
            "{f}: {got:?} vs {want:?}"
        );
    }
    write_glb(&d.join("t.glb"), &[]);
    let parts = read_parts(&d.join("t.glb")).unwrap();
    let names: Vec<&str> = parts.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["leg_a", "leg_b", "top"]);
    // Instancing: the same unit box at x = −1 and x = +1.
    assert!(close(bbox(&parts[0].1).0, [-1.5, -0.5, -0.5]));
    assert!(close(bbox(&parts[1].1).1, [1.5, 0.5, 0.5]));
    // Two primitives in one part, under the parent's matrix (y + 2) and its own turn.
    assert_eq!(parts[2].1.faces.len(), 24);
    assert!(close(bbox(&parts[2].1).0, [-0.5, 1.5, -0.5]));
    // A compressed file is refused, naming the extension.
    write_glb(&d.join("draco.glb"), &["KHR_draco_mesh_compression"]);
    let err = read_parts(&d.join("draco.glb")).unwrap_err().to_string();
    assert!(
        err.contains("draco.glb") && err.contains("KHR_draco_mesh_compression"),
        "{err}"
    );
    let err = read_parts(&d.join("nothing.fbx")).unwrap_err().to_string();
    assert!(err.contains("nothing.fbx"), "{err}");
}

#[test]
fn import_writes_partnet_layout_that_prepares_and_skips_bad_items_with_reasons() {
    let tmp = tempfile::tempdir().unwrap();
    let input = tmp.path().join("in");
    std::fs::create_dir_all(&input).unwrap();
    let parts = table_parts();
    // One OBJ whose objects are the parts, Z-up in centimetres.
    let zup: Vec<(String, TriMesh)> = parts
        .iter()
        .map(|(n, m)| {
            (
                n.clone(),
                m.map_vertices(|p| {
                    let q = fit_data::axes::UpAxis::Z.from_training(p);
                    [q[0] * 100.0, q[1] * 100.0, q[2] * 100.0]
                }),
            )
        })
        .collect();
    fit_data::mesh::write_obj_objects(&input.join("table_obj.obj"), &zup).unwrap();
    // A folder of one binary STL a part, Z-up in centimetres as well.
    let folder = input.join("table_stl");
    std::fs::create_dir_all(&folder).unwrap();
    for (n, m) in &zup {
        write_stl_binary(&folder.join(format!("{n}.stl")), m);
    }
    // Bad items: a NaN, a degenerate part, too many parts, a compressed glTF, an empty folder.
    let mut nan = zup.clone();
    nan[1].1.vertices[0][0] = f32::NAN;
    fit_data::mesh::write_obj_objects(&input.join("bad_nan.obj"), &nan).unwrap();
    let mut flat = zup.clone();
    flat[2].1 = flat[2].1.map_vertices(|_| [1.0, 2.0, 3.0]);
    fit_data::mesh::write_obj_objects(&input.join("bad_flat.obj"), &flat).unwrap();
    let many: Vec<(String, TriMesh)> = (0..25)
        .map(|i| {
            (
                format!("p{i}"),
                boxed([0.1, 0.1, 0.1], [i as f64, 0.0, 0.0]),
            )
        })
        .collect();
    fit_data::mesh::write_obj_objects(&input.join("bad_many.obj"), &many).unwrap();
    write_glb(&input.join("bad_draco.glb"), &["EXT_meshopt_compression"]);
    std::fs::create_dir_all(input.join("bad_empty")).unwrap();

    let out = tmp.path().join("partnet");
    let mut opts = ImportOptions::new(&input, "table", &out);
    opts.up = fit_data::axes::UpAxis::Z;
    opts.metres_per_unit = fit_data::import::unit_in_metres("cm").unwrap();
    let report = import(&opts).unwrap();
    assert_eq!(
        report.items,
        vec![("table_obj".to_string(), 5), ("table_stl".to_string(), 5)]
    );
    let counts = report.skip_counts();
    for (reason, n) in [
        ("non_finite", 1),
        ("degenerate", 1),
        ("too_many_parts", 1),
        ("compressed", 1),
        ("no_parts", 1),
    ] {
        assert_eq!(
            counts.get(reason),
            Some(&n),
            "{reason}: {:?}",
            report.skipped
        );
    }
    for s in &report.skipped {
        assert!(s.detail.contains(&s.item), "{s:?}");
    }
    // The parts come back +Y up in metres, posed as assembled.
    for item in ["table_obj", "table_stl"] {
        let leaves =
            fit_data::partnet::leaves(&fit_data::partnet::read_hierarchy(&out.join(item)).unwrap());
        let meshes: Vec<TriMesh> = leaves
            .iter()
            .map(|l| fit_data::prepare::load_leaf(&out.join(item), l).unwrap())
            .collect();
        // The STL folder's parts come in file-name order: compare the boxes as sets.
        let sorted = |ms: Vec<&TriMesh>| {
            let mut b: Vec<([f32; 3], [f32; 3])> = ms.into_iter().map(bbox).collect();
            b.sort_by(|x, y| x.0.partial_cmp(&y.0).unwrap());
            b
        };
        let (w, g) = (
            sorted(parts.iter().map(|(_, m)| m).collect()),
            sorted(meshes.iter().collect()),
        );
        for (w, g) in w.iter().zip(&g) {
            assert!(close(w.0, g.0) && close(w.1, g.1), "{item}: {w:?} vs {g:?}");
        }
    }
    // A second import into the same folder is refused unless forced.
    let again = import(&opts).unwrap_err().to_string();
    assert!(
        again.contains("--force") && again.contains("table_obj"),
        "{again}"
    );
    opts.force = true;
    import(&opts).unwrap();
    // PartNet's layout: prepare finds the split files and the items.
    let prep = tmp.path().join("prep");
    let mut opts = fit_data::prepare::PrepareOptions::new(&out, "table", &prep);
    opts.settings.points_per_part = 64;
    opts.settings.dense_points = 640;
    let rep = fit_data::prepare::prepare(&opts).unwrap();
    assert!(
        rep.split_source.starts_with("split files"),
        "{}",
        rep.split_source
    );
    let test = fit_data::prepared::Dataset::load(&prep, fit_data::partnet::Split::Test).unwrap();
    assert_eq!(test.shapes.len(), 2);
    // The four legs are one geometric class, the top another (the OBJ item lists the top
    // first, the STL folder last).
    let mut ids: Vec<Vec<i64>> = test.shapes.iter().map(|s| s.geo_part_ids.clone()).collect();
    ids.sort();
    assert_eq!(ids, vec![vec![0, 0, 0, 0, 1], vec![0, 1, 1, 1, 1]]);
}
