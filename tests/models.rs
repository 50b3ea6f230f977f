//! Model folders: `fit-train export` writes one from a run, `fit-complete --model` finds it by
//! path or by name (`FIT_MODELS`) and completes with it exactly as with the run; a model of
//! another frame, a card of another format and a folder that is not a model are one-line
//! errors; the example `fit-data example` writes is what fit-complete reads.

use std::path::Path;

#[allow(dead_code)]
mod util;
use util::{RunExt, bin, trained};

fn export(run: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    bin("fit-train")
        .arg("export")
        .arg("--run")
        .arg(run)
        .arg("--out")
        .arg(out)
        .args([
            "--recipe",
            "configs/tiny.toml",
            "--generator",
            "v1",
            "--commit",
            "0000000",
            "--machine",
            "test",
        ])
        .args(extra)
        .output()
        .unwrap()
}

fn complete(model_args: &[&std::ffi::OsStr], dir: &Path, out: &Path) -> std::process::Output {
    bin("fit-complete")
        .arg("--quiet")
        .args(model_args)
        .arg("--assembly")
        .arg(dir.join("example/assembly.obj"))
        .arg("--toolkit")
        .arg(dir.join("example/toolkit.obj"))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn one_line_error(o: &std::process::Output, needles: &[&str]) {
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err:?}");
    }
}

#[test]
fn an_exported_model_completes_as_its_run_does() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let trained = trained("frame = \"given\"");
    let (run, prep) = (trained.run, trained.prep);

    // The example: a v1 chair of another seed with a part taken away.
    let ex = fit_data::example::example(fit_data::synth::Generator::V1, "chair", 5, 0, 4).unwrap();
    ex.write(&dir.join("example")).unwrap();
    assert_eq!(ex.toolkit.len(), 5);

    let models = dir.join("models");
    let folder = models.join("chair");
    let o = export(&run, &folder, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["model.safetensors", "card.json", "config.toml", "README.md"] {
        assert!(folder.join(f).is_file(), "{f} missing");
    }
    let card = fit_train::bundle::read_card(&folder).unwrap();
    assert_eq!(
        (card.name.as_str(), card.category.as_str()),
        ("chair", "chair")
    );
    assert_eq!(card.prepare.points_per_part, 64);
    assert_eq!(card.frame, fit_data::frame::Frame::Given);
    assert_eq!(card.epoch, checkpoint_best(&run));
    assert!(card.calibration.is_some());
    // Not written over without --replace.
    one_line_error(
        &export(&run, &folder, &[]),
        &["already exists", "--replace"],
    );
    assert!(export(&run, &folder, &["--replace"]).status.success());

    // The model folder and the run give the same completion, digit for digit.
    let by_run = dir.join("by-run");
    let by_model = dir.join("by-model");
    let o = complete(&["--checkpoint".as_ref(), run.as_os_str()], dir, &by_run);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = complete(&["--model".as_ref(), folder.as_os_str()], dir, &by_model);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |d: &Path| {
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("completion.json")).unwrap())
                .unwrap();
        (v["scores"].clone(), v["chosen"].clone())
    };
    assert_eq!(read(&by_run), read(&by_model));
    assert_eq!(
        std::fs::read(by_run.join("completed.obj")).unwrap(),
        std::fs::read(by_model.join("completed.obj")).unwrap()
    );

    // By name, through FIT_MODELS.
    let by_name = dir.join("by-name");
    bin("fit-complete")
        .env("FIT_MODELS", &models)
        .args(["--quiet", "--model", "chair", "--assembly"])
        .arg(dir.join("example/assembly.obj"))
        .arg("--toolkit")
        .arg(dir.join("example/toolkit.obj"))
        .arg("--out")
        .arg(&by_name)
        .succeeds();
    assert_eq!(read(&by_name), read(&by_model));
    let o = bin("fit-complete")
        .env("FIT_MODELS", &models)
        .args([
            "--model",
            "sofa",
            "--assembly",
            "a.obj",
            "--toolkit",
            "t.obj",
            "--out",
        ])
        .arg(dir.join("x"))
        .fails();
    one_line_error(&o, &["no model 'sofa'", "FIT_MODELS"]);

    // A card of another format version, a folder without a card.
    let card_path = folder.join("card.json");
    let text = std::fs::read_to_string(&card_path).unwrap();
    std::fs::write(
        &card_path,
        text.replace("\"format_version\": 1", "\"format_version\": 99"),
    )
    .unwrap();
    one_line_error(
        &complete(
            &["--model".as_ref(), folder.as_os_str()],
            dir,
            &dir.join("x"),
        ),
        &["card.json", "format 99"],
    );
    one_line_error(
        &complete(&["--model".as_ref(), prep.as_os_str()], dir, &dir.join("x")),
        &["not a model folder"],
    );
}

#[test]
fn a_model_of_the_shape_frame_is_refused_unless_allowed() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let run = trained("").run;
    fit_data::example::example(fit_data::synth::Generator::V1, "chair", 5, 0, 4)
        .unwrap()
        .write(&dir.join("example"))
        .unwrap();
    let o = complete(
        &["--checkpoint".as_ref(), run.as_os_str()],
        dir,
        &dir.join("x"),
    );
    one_line_error(&o, &["complete shape's frame", "--allow-other-frame"]);
    let o = complete(
        &[
            "--allow-other-frame".as_ref(),
            "--checkpoint".as_ref(),
            run.as_os_str(),
        ],
        dir,
        &dir.join("y"),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn checkpoint_best(run: &Path) -> usize {
    fit_train::train::checkpoint::best(run).unwrap()
}
