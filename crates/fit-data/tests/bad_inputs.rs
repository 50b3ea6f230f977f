//! Every kind of bad input is a counted skip whose detail names the file and the problem, or,
//! for the run's own inputs, an error naming the file. Nothing panics.

use std::path::Path;

use fit_data::partnet::Split;
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::{Manifest, PrepareSettings};

fn run(pn: &Path, out: &Path) -> fit_data::Result<fit_data::prepare::PrepareReport> {
    let settings = PrepareSettings {
        points_per_part: 64,
        dense_points: 256,
        ..PrepareSettings::defaults()
    };
    prepare(&PrepareOptions {
        partnet: pn.into(),
        category: "chair".into(),
        out: out.into(),
        split_dir: None,
        settings,
        force: false,
        progress: false,
    })
}

fn first_obj(shape: &Path) -> std::path::PathBuf {
    let mut objs: Vec<_> = std::fs::read_dir(shape.join("objs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    objs.sort();
    objs[0].clone()
}

#[test]
fn each_bad_shape_is_skipped_with_its_reason_and_file() {
    let tmp = tempfile::tempdir().unwrap();
    let pn = tmp.path().join("partnet");
    // 20 shapes: 14 train, 4 val, 2 test; damage train shapes 0..=9.
    let splits = fit_data::synth::generate("chair", 20, 4, &pn).unwrap();
    let ids = &splits[0];
    let dir = |i: usize| pn.join(&ids[i]);
    std::fs::write(dir(0).join("result_after_merging.json"), "{ not json").unwrap();
    let missing = first_obj(&dir(1));
    std::fs::remove_file(&missing).unwrap();
    let empty = first_obj(&dir(2));
    std::fs::write(&empty, "# nothing\n").unwrap();
    let nan = first_obj(&dir(3));
    std::fs::write(&nan, "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let flat = first_obj(&dir(4));
    std::fs::write(&flat, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        dir(5).join("result_after_merging.json"),
        r#"[{"name":"chair","id":0,"objs":["new-0"]}]"#,
    )
    .unwrap();
    let many: Vec<String> = (0..21)
        .map(|i| format!(r#"{{"name":"leg","id":{},"objs":["new-0"]}}"#, i + 1))
        .collect();
    std::fs::write(
        dir(6).join("result_after_merging.json"),
        format!(
            r#"[{{"name":"chair","id":0,"children":[{}]}}]"#,
            many.join(",")
        ),
    )
    .unwrap();
    std::fs::remove_dir_all(dir(7)).unwrap();
    let garbage = first_obj(&dir(8));
    std::fs::write(&garbage, "v 1 2\nf 1 2 3 4 5\n").unwrap();
    let huge = first_obj(&dir(9));
    std::fs::write(&huge, "v -3e38 0 0\nv 3e38 0 0\nv 0 3e38 0\nf 1 2 3\n").unwrap();

    let report = run(&pn, &tmp.path().join("prep")).unwrap();
    let train = &report.splits[&Split::Train];
    assert_eq!(train.prepared, 14 - 10);
    let manifest = Manifest::read(&tmp.path().join("prep"), Split::Train).unwrap();
    let detail = |i: usize| {
        manifest
            .skipped
            .iter()
            .find(|s| s.id == ids[i])
            .unwrap_or_else(|| panic!("shape {i} not skipped"))
    };
    let expect = [
        (
            0,
            "unreadable_json",
            "result_after_merging.json".to_string(),
        ),
        (
            1,
            "missing_mesh",
            missing.file_name().unwrap().to_string_lossy().into_owned(),
        ),
        (
            2,
            "empty_mesh",
            empty.file_name().unwrap().to_string_lossy().into_owned(),
        ),
        (
            3,
            "nan_mesh",
            nan.file_name().unwrap().to_string_lossy().into_owned(),
        ),
        (
            4,
            "degenerate_part",
            flat.file_name().unwrap().to_string_lossy().into_owned(),
        ),
        (5, "too_few_parts", ids[5].clone()),
        (6, "too_many_parts", ids[6].clone()),
        (7, "missing_shape", ids[7].clone()),
        (
            8,
            "unreadable_mesh",
            garbage.file_name().unwrap().to_string_lossy().into_owned(),
        ),
        (
            9,
            "too_large_mesh",
            huge.file_name().unwrap().to_string_lossy().into_owned(),
        ),
    ];
    for (i, reason, file) in expect {
        let s = detail(i);
        assert_eq!(s.reason, reason, "shape {i}: {}", s.detail);
        assert!(
            s.detail.contains(&file),
            "shape {i}: detail '{}' does not name {file}",
            s.detail
        );
        assert!(!s.detail.contains('\n'), "one line");
        assert_eq!(train.skip_counts[reason], 1);
    }
}

#[test]
fn broken_run_inputs_are_errors_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let pn = tmp.path().join("partnet");
    fit_data::synth::generate("chair", 3, 0, &pn).unwrap();
    let split = pn.join("train_val_test_split").join("Chair.val.json");
    std::fs::write(&split, "[{]").unwrap();
    let err = run(&pn, &tmp.path().join("prep")).unwrap_err().to_string();
    assert!(err.contains("Chair.val.json"), "{err}");
    let err = run(&tmp.path().join("nowhere"), &tmp.path().join("prep"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("nowhere"), "{err}");
}
