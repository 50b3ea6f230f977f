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

/// The second generator: its three categories prepare, have real furniture's part counts,
/// leaning members in chairs and tables, identical parts, no exact mirror images, and repeat
/// for a seed.
#[test]
fn the_second_generator_makes_real_looking_furniture() {
    use fit_data::synth::Generator;
    let tmp = tempfile::tempdir().unwrap();
    for category in ["chair", "table", "storage"] {
        let pn = tmp.path().join(category);
        fit_data::synth::generate_with(
            Generator::V2,
            category,
            40,
            7,
            &pn,
            fit_data::axes::UpAxis::Y,
        )
        .unwrap();
        let again = tmp.path().join(format!("{category}-again"));
        fit_data::synth::generate_with(
            Generator::V2,
            category,
            40,
            7,
            &again,
            fit_data::axes::UpAxis::Y,
        )
        .unwrap();
        assert_eq!(
            tree_hash(&pn),
            tree_hash(&again),
            "{category}: not deterministic"
        );
        let prep = tmp.path().join(format!("{category}-prep"));
        let mut opts = fit_data::prepare::PrepareOptions::new(&pn, category, &prep);
        opts.settings.points_per_part = 128;
        opts.settings.dense_points = 1280;
        let report = fit_data::prepare::prepare(&opts).unwrap();
        let skipped: usize = report
            .splits
            .values()
            .map(|r| r.skip_counts.values().sum::<usize>())
            .sum();
        assert_eq!(skipped, 0, "{category}: shapes skipped");
        let splits: Vec<_> = fit_data::partnet::Split::ALL
            .iter()
            .map(|&s| fit_data::prepared::Dataset::load(&prep, s).unwrap())
            .collect();
        let r = fit_data::stats::realism(&splits);
        assert_eq!(r.items, 40);
        assert!(
            (3.0..=20.0).contains(&r.parts[2]) && r.parts[3] <= 20.0,
            "{category}: {r:?}"
        );
        assert!(r.identical_share > 0.4, "{category}: {r:?}");
        // No exact mirror images: every item's residual is above an exact mirror's (0).
        let exact = splits
            .iter()
            .flat_map(|d| &d.manifest.shapes)
            .filter(|s| s.sym_residual < 1e-6)
            .count();
        assert_eq!(exact, 0, "{category}: exact mirror images");
        if category != "storage" {
            assert!(r.oblique_share > 0.15, "{category}: {r:?}");
        }
    }
    let err = fit_data::synth::generate_with(
        Generator::V2,
        "lamp",
        1,
        0,
        tmp.path(),
        fit_data::axes::UpAxis::Y,
    )
    .unwrap_err();
    assert!(err.to_string().contains("generator v2"), "{err}");
}

/// The examples in the repository (`examples/CATEGORY/`, what README's first command completes)
/// are what `fit-data example` writes today, byte for byte: regenerate them with
/// `fit-data example --category CATEGORY --out examples/CATEGORY` after a generator change.
#[test]
fn the_committed_examples_are_what_fit_data_example_writes() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let tmp = tempfile::tempdir().unwrap();
    for category in ["chair", "table", "storage"] {
        let ex =
            fit_data::example::example(fit_data::synth::Generator::V2, category, 7, 0, 5).unwrap();
        let out = tmp.path().join(category);
        ex.write(&out).unwrap();
        for f in ["assembly.obj", "toolkit.obj", "answer.json"] {
            assert_eq!(
                std::fs::read(out.join(f)).unwrap(),
                std::fs::read(root.join(category).join(f)).unwrap(),
                "examples/{category}/{f} differs from `fit-data example --category {category}`"
            );
        }
    }
}
