//! synth → prepare → load, end to end on procedural data.

use std::path::Path;

use fit_data::geometry::dist2;
use fit_data::partnet::{self, Split};
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::{Dataset, Manifest, PrepareSettings};

fn settings() -> PrepareSettings {
    // Fewer points than the default keep the test fast; the code paths are the same.
    PrepareSettings {
        points_per_part: 256,
        dense_points: 2048,
        ..PrepareSettings::defaults()
    }
}

fn options(partnet: &Path, out: &Path) -> PrepareOptions {
    PrepareOptions {
        partnet: partnet.into(),
        category: "chair".into(),
        out: out.into(),
        split_dir: None,
        settings: settings(),
        force: false,
        progress: false,
    }
}

#[test]
fn synth_prepare_load_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let (pn, prep) = (tmp.path().join("partnet"), tmp.path().join("prep"));
    let splits = fit_data::synth::generate("chair", 10, 5, &pn).unwrap();
    let report = prepare(&options(&pn, &prep)).unwrap();
    assert_eq!(report.splits[&Split::Train].prepared, splits[0].len());

    for (split, ids) in Split::ALL.iter().zip(&splits) {
        let data = Dataset::load(&prep, *split).unwrap();
        let got: Vec<&str> = data.shapes.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(got, ids.iter().map(String::as_str).collect::<Vec<_>>());
        for (shape, entry) in data.shapes.iter().zip(&data.manifest.shapes) {
            let leaves = partnet::leaves(&partnet::read_hierarchy(&pn.join(&shape.id)).unwrap());
            assert_eq!(shape.num_parts(), leaves.len());
            assert_eq!(
                entry.labels,
                leaves.iter().map(|l| l.label.clone()).collect::<Vec<_>>()
            );
            assert!(shape.part_pcs.iter().all(|p| p.len() == 256));
            for (i, label) in entry.labels.iter().enumerate() {
                assert_eq!(data.manifest.classes[shape.part_ids[i] as usize], *label);
            }
            // Shape normalisation: the posed parts fill a box of diagonal ≈ 1 centred at 0.
            let all: Vec<_> = (0..shape.num_parts())
                .flat_map(|i| shape.posed_part(i))
                .collect();
            let (lo, hi) = fit_data::geometry::bbox(&all);
            let diag = dist2(&lo, &hi).sqrt();
            assert!(diag > 0.9 && diag <= 1.0 + 1e-4, "diag {diag}");
            // Canonical clouds are centred.
            for p in &shape.part_pcs {
                let c = fit_data::canonical::centroid(p);
                assert!(c.iter().all(|x| x.abs() < 1e-4), "{c:?}");
            }
            // The chairs are mirror-symmetric about x = 0.
            assert!(
                shape.sym_plane[0].abs() > 0.99 && shape.sym_plane[3].abs() < 0.02,
                "{:?}",
                shape.sym_plane
            );
            assert!(entry.sym_residual < 2e-3, "residual {}", entry.sym_residual);
            // Every seat touches something, and contacts are symmetric.
            let seat = entry
                .labels
                .iter()
                .position(|l| l.ends_with("seat_surface"))
                .unwrap();
            assert!((0..shape.num_parts()).any(|j| shape.contact(seat, j)[0] == 1.0));
            for i in 0..shape.num_parts() {
                for j in 0..shape.num_parts() {
                    assert_eq!(shape.contact(i, j)[0], shape.contact(j, i)[0]);
                }
            }
            // Contact points agree at ground truth: T_i(c_ij) = T_j(c_ji).
            for i in 0..shape.num_parts() {
                for j in 0..shape.num_parts() {
                    let (a, b) = (shape.contact(i, j), shape.contact(j, i));
                    if a[0] == 1.0 {
                        let pa = shape.part_poses[i].apply(&[[a[1], a[2], a[3]]])[0];
                        let pb = shape.part_poses[j].apply(&[[b[1], b[2], b[3]]])[0];
                        assert!(dist2(&pa, &pb) < 1e-8);
                    }
                }
            }
            // Legs of one chair are geometrically identical.
            let legs: Vec<i64> = entry
                .labels
                .iter()
                .enumerate()
                .filter(|(_, l)| l.ends_with("regular_leg_base/leg"))
                .map(|(i, _)| shape.geo_part_ids[i])
                .collect();
            let ext: Vec<_> = entry
                .labels
                .iter()
                .enumerate()
                .filter(|(_, l)| l.ends_with("regular_leg_base/leg"))
                .map(|(i, _)| fit_data::canonical::extents(&shape.part_pcs[i]))
                .collect();
            assert!(
                legs.windows(2).all(|w| w[0] == w[1]),
                "legs in classes {legs:?} {ext:?}"
            );
        }
    }
}

#[test]
fn preparation_is_deterministic_idempotent_and_forceable() {
    let tmp = tempfile::tempdir().unwrap();
    let pn = tmp.path().join("partnet");
    fit_data::synth::generate("lamp", 5, 2, &pn).unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    prepare(&options(&pn, &a).with_category("lamp")).unwrap();
    prepare(&options(&pn, &b).with_category("lamp")).unwrap();
    for split in Split::ALL {
        for s in Manifest::read(&a, split).unwrap().shapes {
            let fa = std::fs::read(a.join(split.name()).join(&s.file)).unwrap();
            let fb = std::fs::read(b.join(split.name()).join(&s.file)).unwrap();
            assert!(fa == fb, "{} differs between two runs", s.file);
        }
    }
    let again = prepare(&options(&pn, &a).with_category("lamp")).unwrap();
    assert!(again.splits.values().all(|r| r.prepared == 0), "{again:?}");
    assert_eq!(again.splits.values().map(|r| r.reused).sum::<usize>(), 5);
    let mut forced = options(&pn, &a).with_category("lamp");
    forced.force = true;
    assert_eq!(
        prepare(&forced)
            .unwrap()
            .splits
            .values()
            .map(|r| r.prepared)
            .sum::<usize>(),
        5
    );
    // An edited mesh makes its shape stale: that shape alone is prepared again, and a mesh
    // broken after the first run is a skip, not a reuse.
    let shapes: Vec<(Split, String)> = Split::ALL
        .iter()
        .flat_map(|&sp| {
            Manifest::read(&a, sp)
                .unwrap()
                .shapes
                .into_iter()
                .map(move |s| (sp, s.id))
        })
        .collect();
    let obj_of = |id: &str| {
        let mut objs: Vec<_> = std::fs::read_dir(pn.join(id).join("objs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        objs.sort();
        objs[0].clone()
    };
    let (edited_split, edited) = shapes[0].clone();
    let npz = a.join(edited_split.name()).join(format!("{edited}.npz"));
    let old_npz = std::fs::read(&npz).unwrap();
    let obj = obj_of(&edited);
    let scaled: String = std::fs::read_to_string(&obj)
        .unwrap()
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(xyz) => {
                let v: Vec<f32> = xyz.split_whitespace().map(|c| c.parse().unwrap()).collect();
                format!("v {} {} {}\n", 3.0 * v[0], 3.0 * v[1], 3.0 * v[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    std::fs::write(&obj, scaled).unwrap();
    let edited_run = prepare(&options(&pn, &a).with_category("lamp")).unwrap();
    assert_eq!(
        edited_run
            .splits
            .values()
            .map(|r| r.prepared)
            .sum::<usize>(),
        1
    );
    assert_eq!(
        edited_run.splits.values().map(|r| r.reused).sum::<usize>(),
        4
    );
    assert_ne!(
        std::fs::read(&npz).unwrap(),
        old_npz,
        "the edited shape was not prepared again"
    );
    let broken = shapes[1].1.clone();
    let intact = std::fs::read(obj_of(&broken)).unwrap();
    std::fs::write(obj_of(&broken), "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let broken_run = prepare(&options(&pn, &a).with_category("lamp")).unwrap();
    assert_eq!(
        broken_run.splits.values().map(|r| r.reused).sum::<usize>(),
        4
    );
    let skipped: Vec<String> = Split::ALL
        .iter()
        .flat_map(|&sp| Manifest::read(&a, sp).unwrap().skipped)
        .map(|s| s.id)
        .collect();
    assert_eq!(skipped, vec![broken.clone()]);
    std::fs::write(obj_of(&broken), intact).unwrap();
    // A category with no shapes is an error listing the categories found.
    let none = prepare(&options(&pn, &a).with_category("sofa"))
        .unwrap_err()
        .to_string();
    assert!(
        none.contains("no shape of category 'sofa'") && none.contains("lamp (5)"),
        "{none}"
    );
    // Other settings make earlier files stale: they are prepared again.
    let mut other = options(&pn, &a).with_category("lamp");
    other.settings.seed = 9;
    assert_eq!(
        prepare(&other)
            .unwrap()
            .splits
            .values()
            .map(|r| r.prepared)
            .sum::<usize>(),
        5
    );
}

trait WithCategory {
    fn with_category(self, c: &str) -> Self;
}
impl WithCategory for PrepareOptions {
    fn with_category(mut self, c: &str) -> Self {
        self.category = c.into();
        self
    }
}

#[test]
fn seeded_split_is_used_without_split_files() {
    let tmp = tempfile::tempdir().unwrap();
    let pn = tmp.path().join("partnet");
    fit_data::synth::generate("table", 10, 1, &pn).unwrap();
    std::fs::remove_dir_all(pn.join("train_val_test_split")).unwrap();
    let prep = tmp.path().join("prep");
    let mut o = options(&pn, &prep).with_category("table");
    o.settings.min_parts_exclusive = 1;
    prepare(&o).unwrap();
    let sizes: Vec<usize> = Split::ALL
        .iter()
        .map(|s| {
            Manifest::read(&prep, *s).unwrap().shapes.len()
                + Manifest::read(&prep, *s).unwrap().skipped.len()
        })
        .collect();
    assert_eq!(sizes, vec![7, 2, 1]);
}

#[test]
fn synth_up_z_writes_the_same_shapes_turned() {
    use fit_data::axes::UpAxis;
    let tmp = tempfile::tempdir().unwrap();
    let (y, z) = (tmp.path().join("y"), tmp.path().join("z"));
    let ids = fit_data::synth::generate("table", 3, 5, &y).unwrap();
    fit_data::synth::generate_up("table", 3, 5, &z, UpAxis::Z).unwrap();
    let id = &ids[0][0];
    let mut objs: Vec<_> = std::fs::read_dir(y.join(id).join("objs"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    objs.sort();
    assert!(!objs.is_empty());
    for name in objs {
        let a = fit_data::mesh::load_obj(&y.join(id).join("objs").join(&name)).unwrap();
        let b = fit_data::mesh::load_obj(&z.join(id).join("objs").join(&name)).unwrap();
        assert_eq!(a.faces, b.faces);
        for (p, q) in a.vertices.iter().zip(&b.vertices) {
            assert_eq!(UpAxis::Z.from_training(p), *q, "{name:?}");
        }
        // Z-up: the table's extent along z is its height, along y its depth.
        let (lo, hi) = fit_data::geometry::bbox(&b.vertices);
        let (la, ha) = fit_data::geometry::bbox(&a.vertices);
        assert!(((hi[2] - lo[2]) - (ha[1] - la[1])).abs() < 1e-6);
    }
}
