//! `scripts/dgl_to_fit.py` round trip: prepared shapes → DGL's file layout (written by a Python
//! snippet) → the converter → fit-data's loader gives back the same parts.
//! Needs `python3` with numpy (`scripts/test.sh` installs it).

use std::path::Path;
use std::process::Command;

use fit_data::partnet::Split;
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::{Dataset, PrepareSettings};

const TO_DGL: &str = r#"
import json, os, sys
import numpy as np
prep, dgl = sys.argv[1], sys.argv[2]
os.makedirs(os.path.join(dgl, "shape_data"), exist_ok=True)
os.makedirs(os.path.join(dgl, "contact_points"), exist_ok=True)
for split in ("train", "val", "test"):
    m = json.load(open(os.path.join(prep, split, "manifest.json")))
    ids = []
    for s in m["shapes"]:
        z = np.load(os.path.join(prep, split, s["file"]))
        d = {k: z[k] for k in ("part_pcs", "part_poses", "part_ids", "geo_part_ids")}
        d["sym"] = np.zeros((len(d["part_ids"]), 3))
        np.save(os.path.join(dgl, "shape_data", s["id"] + "_level3.npy"), d, allow_pickle=True)
        np.save(os.path.join(dgl, "contact_points", "pairs_with_contact_points_" + s["id"] + "_level3.npy"), z["contact_points"])
        ids.append(int(s["id"]))
    np.save(os.path.join(dgl, "Chair." + split + ".npy"), np.array(ids))
"#;

fn python_with_numpy() -> bool {
    Command::new("python3")
        .args(["-c", "import numpy"])
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
fn dgl_files_convert_to_the_same_parts() {
    assert!(
        python_with_numpy(),
        "this test needs python3 with numpy: run `pip install numpy` (scripts/test.sh does)"
    );
    let tmp = tempfile::tempdir().unwrap();
    let (pn, prep, dgl, back) = (
        tmp.path().join("pn"),
        tmp.path().join("prep"),
        tmp.path().join("dgl"),
        tmp.path().join("back"),
    );
    fit_data::synth::generate("chair", 4, 8, &pn).unwrap();
    let settings = PrepareSettings {
        points_per_part: 128,
        dense_points: 1024,
        ..PrepareSettings::defaults()
    };
    prepare(&PrepareOptions {
        partnet: pn,
        category: "chair".into(),
        out: prep.clone(),
        split_dir: None,
        settings,
        force: false,
        progress: false,
    })
    .unwrap();
    let run = |args: &[&Path]| {
        let out = Command::new("python3").args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&[Path::new("-c"), Path::new(TO_DGL), &prep, &dgl]);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/dgl_to_fit.py");
    run(&[
        &script,
        Path::new("--dgl"),
        &dgl,
        Path::new("--category"),
        Path::new("chair"),
        Path::new("--out"),
        &back,
    ]);
    for split in Split::ALL {
        let (a, b) = (
            Dataset::load(&prep, split).unwrap(),
            Dataset::load(&back, split).unwrap(),
        );
        assert_eq!(a.shapes.len(), b.shapes.len());
        for (x, y) in a.shapes.iter().zip(&b.shapes) {
            assert_eq!(x.id, y.id);
            assert_eq!(x.part_pcs, y.part_pcs);
            assert_eq!(x.part_poses, y.part_poses);
            assert_eq!(x.geo_part_ids, y.geo_part_ids);
            assert_eq!(x.contact_points, y.contact_points);
            // Same search, f64 in both: the planes agree closely.
            let dot: f32 = (0..3).map(|i| x.sym_plane[i] * y.sym_plane[i]).sum();
            assert!(
                dot > 0.999 && (x.sym_plane[3] - y.sym_plane[3]).abs() < 0.01,
                "{:?} vs {:?}",
                x.sym_plane,
                y.sym_plane
            );
        }
    }
}
