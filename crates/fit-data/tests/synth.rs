//! The procedural generator makes the task real: varied structure and dimensions, identical
//! parts, symmetry, contact, valid closed meshes, and determinism.

use fit_data::partnet;

#[test]
fn generated_shapes_have_the_promised_properties() {
    let tmp = tempfile::tempdir().unwrap();
    for category in fit_data::synth::CATEGORIES {
        let pn = tmp.path().join(category);
        let splits = fit_data::synth::generate(category, 40, 11, &pn).unwrap();
        assert_eq!(splits.iter().map(Vec::len).sum::<usize>(), 40);
        let mut part_counts = std::collections::BTreeSet::new();
        let mut structures = std::collections::BTreeSet::new();
        let mut heights: Vec<[f32; 3]> = Vec::new();
        for id in splits.iter().flatten() {
            let dir = pn.join(id);
            let meta = partnet::read_meta(&dir).unwrap();
            assert_eq!(meta.model_cat.to_lowercase(), category);
            assert_eq!(&meta.anno_id, id);
            let leaves = partnet::leaves(&partnet::read_hierarchy(&dir).unwrap());
            assert!(
                (3..=20).contains(&leaves.len()),
                "{category} {id}: {} parts",
                leaves.len()
            );
            part_counts.insert(leaves.len());
            let mut labels: Vec<&str> = leaves.iter().map(|l| l.label.as_str()).collect();
            labels.sort();
            labels.dedup();
            structures.insert(labels.join(","));
            let mut all = Vec::new();
            for leaf in &leaves {
                all.extend(fit_data::prepare::load_leaf(&dir, leaf).unwrap().vertices);
            }
            let (lo, hi) = fit_data::geometry::bbox(&all);
            heights.push([hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]);
        }
        assert!(
            part_counts.len() >= 5,
            "{category}: part counts {part_counts:?}"
        );
        assert!(
            structures.len() >= 4,
            "{category}: only {} structures",
            structures.len()
        );
        // Dimensions vary between shapes: on every axis the largest is 15% above the smallest.
        for axis in 0..3 {
            let (lo, hi) = heights.iter().fold((f32::MAX, f32::MIN), |(l, h), e| {
                (l.min(e[axis]), h.max(e[axis]))
            });
            assert!(
                hi > 1.15 * lo,
                "{category}: axis {axis} extents barely vary ({lo}..{hi})"
            );
        }
    }
}

#[test]
fn generation_is_deterministic_for_a_seed() {
    let tmp = tempfile::tempdir().unwrap();
    let read_all = |dir: &std::path::Path| {
        let mut files = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p)
                } else {
                    files.push((
                        p.strip_prefix(dir).unwrap().to_path_buf(),
                        std::fs::read(&p).unwrap(),
                    ))
                }
            }
        }
        files.sort();
        files
    };
    for (name, seed) in [("a", 3), ("b", 3), ("c", 4)] {
        fit_data::synth::generate("chair", 6, seed, &tmp.path().join(name)).unwrap();
    }
    assert!(read_all(&tmp.path().join("a")) == read_all(&tmp.path().join("b")));
    assert!(read_all(&tmp.path().join("a")) != read_all(&tmp.path().join("c")));
    assert!(
        fit_data::synth::generate("sofa", 1, 0, tmp.path())
            .unwrap_err()
            .to_string()
            .contains("sofa")
    );
}

#[test]
fn synth_preview_draws_a_contact_sheet() {
    let tmp = tempfile::tempdir().unwrap();
    let png = tmp.path().join("sheet.png");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fit-data"))
        .args(["synth", "--category", "table", "--count", "6", "--out"])
        .arg(tmp.path().join("pn"))
        .arg("--preview")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap().to_rgb8();
    // 6 tiles in rows of 4: two rows of 240-pixel tiles plus captions.
    assert_eq!(img.width(), 4 * 240);
    assert!(img.height() > 2 * 240);
    let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        inked > 6 * 2000,
        "the sheet is nearly blank ({inked} pixels drawn)"
    );
}

/// A hash of every file under `root` (relative paths and bytes, in sorted order).
fn tree_hash(root: &std::path::Path) -> u64 {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(root, &mut files);
    files.sort();
    let mut parts: Vec<Vec<u8>> = Vec::new();
    for f in &files {
        parts.push(
            f.strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .into_owned()
                .into_bytes(),
        );
        parts.push(std::fs::read(f).unwrap());
    }
    let refs: Vec<&[u8]> = parts.iter().map(Vec::as_slice).collect();
    fit_data::prepare::stable_hash(&refs)
}

/// The first generator (`--generator v1`) writes the same bytes as when the tables that use it
/// were made: its shapes are frozen, new furniture goes to the other generators.
#[test]
fn the_first_generator_is_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let mut hashes = Vec::new();
    for category in ["chair", "table", "lamp"] {
        let pn = tmp.path().join(category);
        fit_data::synth::generate(category, 12, 3, &pn).unwrap();
        hashes.push(tree_hash(&pn));
    }
    assert_eq!(
        hashes,
        vec![
            11913862173080301936u64,
            14153417579183982519,
            9662946997444660746
        ],
        "{hashes:?}"
    );
}
