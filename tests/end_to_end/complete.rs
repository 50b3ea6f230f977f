//! Completing a user's assembly through `fit-complete`: k parts added and moved rigidly, the
//! Z-up files of a Blender user, and bad input as one line naming the file.

use std::path::{Path, PathBuf};

use crate::util::{RunExt, bin, trained};

/// A procedural chair's parts (one per OBJ file of its PartNet folder), in PartNet's frame.
fn chair_parts(pn: &Path, id: &str) -> Vec<(String, fit_data::mesh::TriMesh)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(pn.join(id).join("objs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            (
                f.file_stem().unwrap().to_string_lossy().into_owned(),
                fit_data::mesh::load_obj(f).unwrap(),
            )
        })
        .collect()
}

/// A random rigid motion applied to a mesh (a loose part lying anywhere in the box).
fn tossed(m: &fit_data::mesh::TriMesh, seed: u64) -> fit_data::mesh::TriMesh {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let pose = fit_data::geometry::Pose::from_array(&[
        rng.random::<f32>() * 2.0 - 1.0,
        rng.random::<f32>(),
        rng.random::<f32>() * 2.0 - 1.0,
        rng.random(),
        rng.random(),
        rng.random(),
        rng.random(),
    ]);
    m.map_vertices(|p| pose.apply(std::slice::from_ref(p))[0])
}

/// The user's data: a procedural chair in millimetres with one part taken out, and a box with
/// that part and three parts of another chair, each tossed to a random pose; the shared tiny
/// run trained in the given parts' frame, the one fit-complete normalises an assembly in.
struct Users {
    run: PathBuf,
    partial: Vec<(String, fit_data::mesh::TriMesh)>,
    toolkit: Vec<(String, fit_data::mesh::TriMesh)>,
    assembly: PathBuf,
    box_: PathBuf,
}

impl Users {
    fn new(dir: &Path) -> Users {
        let trained = trained("frame = \"given\"");
        let mm = |m: &fit_data::mesh::TriMesh| {
            m.map_vertices(|p| [p[0] * 1000.0, p[1] * 1000.0, p[2] * 1000.0])
        };
        let mut parts = chair_parts(&trained.partnet, "100000");
        let removed = parts.remove(2);
        let partial: Vec<_> = parts.iter().map(|(n, m)| (n.clone(), mm(m))).collect();
        let other = chair_parts(&trained.partnet, "100001");
        let mut toolkit = vec![(format!("removed-{}", removed.0), tossed(&mm(&removed.1), 1))];
        toolkit.extend(
            other
                .iter()
                .take(3)
                .enumerate()
                .map(|(i, (n, m))| (format!("other-{n}"), tossed(&mm(m), 10 + i as u64))),
        );
        let (assembly, box_) = (dir.join("partial.obj"), dir.join("parts.obj"));
        fit_data::mesh::write_obj_objects(&assembly, &partial).unwrap();
        fit_data::mesh::write_obj_objects(&box_, &toolkit).unwrap();
        Users {
            run: trained.run,
            partial,
            toolkit,
            assembly,
            box_,
        }
    }

    /// `fit-complete --k K` with the shared run on these files.
    fn complete(
        &self,
        assembly: &Path,
        toolkit: &Path,
        k: &str,
        out: &Path,
    ) -> std::process::Output {
        bin("fit-complete")
            .args(["--quiet", "--k", k, "--checkpoint"])
            .arg(&self.run)
            .arg("--assembly")
            .arg(assembly)
            .arg("--toolkit")
            .arg(toolkit)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    }
}

/// k = 1, 2 and auto: the given parts come back unchanged under their own names, each added
/// part is its own mesh moved rigidly, completion.png is drawn.
#[test]
fn fit_complete_adds_k_parts_moved_rigidly() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let u = Users::new(dir);
    assert!(
        fit_train::eval::calibration::path(&u.run).is_file(),
        "training writes the --k auto threshold"
    );
    for (k, added) in [("1", Some(1)), ("2", Some(2)), ("auto", None)] {
        let out = dir.join(format!("done-{k}"));
        let o = u.complete(&u.assembly, &u.box_, k, &out);
        assert!(
            o.status.success(),
            "--k {k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let objects = fit_data::mesh::load_obj_objects(&out.join("completed.obj")).unwrap();
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("completion.json")).unwrap())
                .unwrap();
        let n = report["chosen"].as_array().unwrap().len();
        assert_eq!(objects.len(), u.partial.len() + n);
        if let Some(a) = added {
            assert_eq!(n, a);
        } else {
            assert!(n >= 1 && report["threshold"].as_f64().is_some(), "{report}");
        }
        assert_eq!(report["scores"].as_array().unwrap().len(), u.toolkit.len());
        // Given parts come back unchanged, under their own names.
        for ((name, mesh), (n2, m2)) in u.partial.iter().zip(&objects) {
            assert_eq!(name, n2);
            assert_eq!(mesh.faces.len(), m2.faces.len());
            assert!(
                mesh.vertices
                    .iter()
                    .zip(&m2.vertices)
                    .all(|(a, b)| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-2))
            );
        }
        // An added part is its own mesh moved rigidly (edge lengths kept).
        let chosen = report["chosen"][0]["candidate"].as_u64().unwrap() as usize;
        let (src, placed) = (&u.toolkit[chosen].1, &objects[u.partial.len()].1);
        let edge = |m: &fit_data::mesh::TriMesh| {
            fit_data::geometry::dist2(
                &m.vertices[m.faces[0][0] as usize],
                &m.vertices[m.faces[0][1] as usize],
            )
            .sqrt()
        };
        assert!((edge(src) - edge(placed)).abs() < 1e-2 * edge(src).max(1.0));
        let png = image::open(out.join("completion.png")).unwrap().to_rgb8();
        let inked = png.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(
            inked > 5000,
            "completion.png is nearly blank ({inked} pixels)"
        );
    }
}

#[test]
fn fit_complete_reads_z_up_files_with_up_z() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let u = Users::new(dir);
    // The same assembly and box written Z-up (as Blender exports): with `--up z` the same
    // parts are chosen with the same scores, and completed.obj is the Y-up result turned into
    // the Z-up frame; the motion in completion.json maps the Z-up candidate onto it.
    use fit_data::axes::UpAxis;
    let z_up = |parts: &[(String, fit_data::mesh::TriMesh)]| -> Vec<_> {
        parts
            .iter()
            .map(|(n, m)| (n.clone(), m.map_vertices(|p| UpAxis::Z.from_training(p))))
            .collect()
    };
    let (assembly_z, box_z) = (dir.join("partial-z.obj"), dir.join("parts-z.obj"));
    let toolkit_z = z_up(&u.toolkit);
    fit_data::mesh::write_obj_objects(&assembly_z, &z_up(&u.partial)).unwrap();
    fit_data::mesh::write_obj_objects(&box_z, &toolkit_z).unwrap();
    let out_z = dir.join("done-z");
    bin("fit-complete")
        .args(["--quiet", "--k", "1", "--up", "z", "--checkpoint"])
        .arg(&u.run)
        .arg("--assembly")
        .arg(&assembly_z)
        .arg("--toolkit")
        .arg(&box_z)
        .arg("--out")
        .arg(&out_z)
        .succeeds();
    let read = |out: &Path| {
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("completion.json")).unwrap())
                .unwrap();
        let objects = fit_data::mesh::load_obj_objects(&out.join("completed.obj")).unwrap();
        (report, objects)
    };
    let out_y = dir.join("done-y");
    let o = u.complete(&u.assembly, &u.box_, "1", &out_y);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (report_y, objects_y) = read(&out_y);
    let (report_z, objects_z) = read(&out_z);
    assert_eq!(
        report_y["chosen"][0]["candidate"],
        report_z["chosen"][0]["candidate"]
    );
    for (a, b) in report_y["scores"]
        .as_array()
        .unwrap()
        .iter()
        .zip(report_z["scores"].as_array().unwrap())
    {
        assert!(
            (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-4,
            "{a} vs {b}"
        );
    }
    let added_y = &objects_y.last().unwrap().1;
    let added_z = &objects_z.last().unwrap().1;
    for (y, z) in added_y.vertices.iter().zip(&added_z.vertices) {
        let turned = UpAxis::Z.from_training(y);
        assert!(
            (0..3).all(|i| (turned[i] - z[i]).abs() < 0.05),
            "{turned:?} vs {z:?} (mm)"
        );
    }
    let chosen = report_z["chosen"][0]["candidate"].as_u64().unwrap() as usize;
    let pose: Vec<f32> = report_z["chosen"][0]["pose"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    let moved = fit_data::geometry::Pose::from_array(&pose).apply(&toolkit_z[chosen].1.vertices);
    for (m, z) in moved.iter().zip(&added_z.vertices) {
        assert!(
            (0..3).all(|i| (m[i] - z[i]).abs() < 0.05),
            "{m:?} vs {z:?} (mm)"
        );
    }
}

#[test]
fn fit_complete_rejects_bad_input_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let u = Users::new(dir);
    // Bad input: one line naming the file (and the part).
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let many: String = (0..21)
        .map(|i| {
            format!(
                "o p{i}\nv {i} 0 0\nv {i} 1 0\nv {i} 0 1\nf {} {} {}\n",
                3 * i + 1,
                3 * i + 2,
                3 * i + 3
            )
        })
        .collect();
    let cases = [
        (
            write("empty.obj", ""),
            u.box_.clone(),
            "1",
            vec!["empty.obj", "no parts"],
        ),
        (
            write("notobj.obj", "\u{89}PNG this is not a mesh\n"),
            u.box_.clone(),
            "1",
            vec!["notobj.obj", "no parts"],
        ),
        (
            write(
                "nofaces.obj",
                &format!("o seat\n{tri}o leg\nv 0 0 0\nv 1 0 0\n"),
            ),
            u.box_.clone(),
            "1",
            vec!["nofaces.obj", "'leg'", "no faces"],
        ),
        (
            write("nan.obj", "o seat\nv 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
            u.box_.clone(),
            "1",
            vec!["nan.obj", "'seat'", "non-finite"],
        ),
        (
            write("many.obj", &many),
            u.box_.clone(),
            "1",
            vec!["many.obj", "21 parts"],
        ),
        (
            u.assembly.clone(),
            u.box_.clone(),
            "5",
            vec!["parts.obj", "fewer than k = 5"],
        ),
    ];
    for (a, t, k, needles) in cases {
        let o = u.complete(&a, &t, k, &dir.join("bad"));
        assert!(!o.status.success(), "{} was accepted", a.display());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        for n in needles {
            assert!(err.contains(n), "{n:?} not in {err:?}");
        }
    }
}
