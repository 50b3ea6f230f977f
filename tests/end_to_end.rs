//! End-to-end tests of the binaries and the training engine on procedural data:
//! synth → prepare → fit-train → fit-eval, resume, a non-finite loss, and every shipped config.

use std::path::{Path, PathBuf};
use std::process::Command;

use fit_data::partnet::Split;
use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::PrepareSettings;
use fit_train::config::Config;
use fit_train::checkpoint;
use fit_train::training::{RunOptions, parameters, train};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// 16 procedural chairs prepared with 64 points per part.
fn prepared(dir: &Path) -> PathBuf {
    let (pn, prep) = (dir.join("partnet"), dir.join("prep"));
    fit_data::synth::generate("chair", 16, 1, &pn).unwrap();
    let settings = PrepareSettings { points_per_part: 64, dense_points: 512, ..PrepareSettings::defaults() };
    prepare(&PrepareOptions { partnet: pn, category: "chair".into(), out: prep.clone(), split_dir: None, settings, force: false, progress: false }).unwrap();
    prep
}

/// The tiny config pointed at `prep` and `out`, with extra TOML lines appended to [train].
fn tiny(prep: &Path, out: &Path, train_extra: &str) -> (Config, String) {
    let text = std::fs::read_to_string(root().join("configs/tiny.toml")).unwrap();
    let text = text
        .replace("prep = \"runs/tiny/prep\"", &format!("prep = {:?}", prep.display().to_string()))
        .replace("out = \"runs/tiny/train\"", &format!("out = {:?}\n{train_extra}", out.display().to_string()));
    (Config::parse(&text, Path::new("tiny.toml")).unwrap(), text)
}

#[test]
fn every_shipped_config_parses() {
    let mut n = 0;
    for entry in std::fs::read_dir(root().join("configs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Config::load(&path).unwrap_or_else(|e| panic!("{e:#}"));
            n += 1;
        }
    }
    assert!(n >= 5, "only {n} configs");
}

#[test]
fn binaries_train_and_print_table_1() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let out = tmp.path().join("run");
    let (_, text) = tiny(&prep, &out, "");
    let cfg_path = tmp.path().join("tiny.toml");
    std::fs::write(&cfg_path, text).unwrap();
    let train = Command::new(env!("CARGO_BIN_EXE_fit-train")).args(["--quiet", "--config"]).arg(&cfg_path).output().unwrap();
    assert!(train.status.success(), "{}", String::from_utf8_lossy(&train.stderr));
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header + 2 epochs:\n{csv}");
    let png = image::open(out.join("curves.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1100, 440));
    let inked = png.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(inked > 2000, "the curves image is nearly blank ({inked} pixels drawn)");
    let dump = tmp.path().join("pred.jsonl");
    let eval = Command::new(env!("CARGO_BIN_EXE_fit-eval"))
        .args(["--quiet", "--k", "1,2", "--config"])
        .arg(&cfg_path)
        .arg("--checkpoint")
        .arg(&out)
        .arg("--dump-predictions")
        .arg(&dump)
        .output()
        .unwrap();
    assert!(eval.status.success(), "{}", String::from_utf8_lossy(&eval.stderr));
    let table = String::from_utf8_lossy(&eval.stdout);
    for needle in ["| k | toolkit | MA ↑ | SCD ↓ | PA ↑ | CA ↑ | samples |", "| 1 | blended |", "| 2 | original |"] {
        assert!(table.contains(needle), "missing {needle:?} in\n{table}");
    }
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("eval/table1-test.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 4);
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&dump).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(!lines.is_empty());
    for l in &lines {
        for key in ["shape", "k", "missing", "toolkit", "scores", "selected", "poses", "metrics"] {
            assert!(l.get(key).is_some(), "no {key} in {l}");
        }
        let k = l["k"].as_u64().unwrap() as usize;
        assert_eq!(l["selected"].as_array().unwrap().len(), k);
        assert_eq!(l["poses"].as_array().unwrap().len(), k);
        assert_eq!(l["scores"].as_array().unwrap().len(), l["toolkit"].as_array().unwrap().len());
    }
    // Table 3 and the random reference run through the same code.
    let t3 = Command::new(env!("CARGO_BIN_EXE_fit-eval")).args(["--quiet", "--table", "3", "--baseline", "random", "--out"]).arg(tmp.path().join("t3")).arg("--config").arg(&cfg_path).output().unwrap();
    assert!(t3.status.success(), "{}", String::from_utf8_lossy(&t3.stderr));
    assert!(String::from_utf8_lossy(&t3.stdout).contains("original / identical"));
    // Bad input: a missing checkpoint is a one-line error naming it.
    let bad = Command::new(env!("CARGO_BIN_EXE_fit-eval")).args(["--quiet", "--checkpoint", "/nonexistent/ck", "--config"]).arg(&cfg_path).output().unwrap();
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("/nonexistent/ck") && err.lines().count() == 1, "{err}");
}

#[test]
fn resumed_run_equals_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let devices = std::slice::from_ref(&device);
    let (a_cfg, a_text) = tiny(&prep, &tmp.path().join("a"), "");
    let a = train(&a_cfg, &a_text, devices, &RunOptions { resume: false, progress: false, stop_after: 0 }).unwrap();
    let (b_cfg, b_text) = tiny(&prep, &tmp.path().join("b"), "");
    train(&b_cfg, &b_text, devices, &RunOptions { resume: false, progress: false, stop_after: 1 }).unwrap();
    assert_eq!(checkpoint::latest_complete(&tmp.path().join("b")), Some(1));
    let b = train(&b_cfg, &b_text, devices, &RunOptions { resume: true, progress: false, stop_after: 0 }).unwrap();
    assert_eq!(a.epochs.len(), 2);
    assert_eq!(b.epochs.len(), 2);
    for (x, y) in a.epochs.iter().zip(&b.epochs) {
        assert_eq!((x.epoch, x.loss, x.val), (y.epoch, y.loss, y.val));
    }
    let last = |run: &Path| checkpoint::load(&checkpoint::resolve(&checkpoint::file(run, "model", 2)).unwrap(), &device).unwrap();
    assert_eq!(parameters(&last(&a.out)), parameters(&last(&b.out)));
    // Only the last epoch and the best one are kept, each with all three records.
    for run in [&a.out, &b.out] {
        let best = checkpoint::best(run).unwrap();
        let mut kept = checkpoint::model_epochs(run);
        kept.dedup();
        assert!(kept.contains(&2) && kept.contains(&best) && kept.len() <= 2, "{kept:?}");
        for kind in ["model", "optim", "scheduler"] {
            assert!(checkpoint::file(run, kind, 2).is_file(), "{kind}-2.bpk");
        }
    }
}

#[test]
fn non_finite_loss_stops_and_keeps_the_last_good_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let devices = std::slice::from_ref(&device);
    let out = tmp.path().join("run");
    let (cfg, text) = tiny(&prep, &out, "");
    train(&cfg, &text, devices, &RunOptions { resume: false, progress: false, stop_after: 1 }).unwrap();
    // Resume with an absurd learning rate: the weights blow up and the loss becomes NaN.
    let blown = text.replace("learning_rate = 1e-3", "learning_rate = 1e30").replace("epochs = 2", "epochs = 4");
    let cfg = Config::parse(&blown, Path::new("blown.toml")).unwrap();
    let err = train(&cfg, &blown, devices, &RunOptions { resume: true, progress: false, stop_after: 0 }).unwrap_err().to_string();
    assert!(err.contains("non-finite loss") && err.contains("last good checkpoint (epoch 1)"), "{err}");
    assert_eq!(checkpoint::latest_complete(&out), Some(1));
    assert_eq!(checkpoint::model_epochs(&out), vec![1]);
    assert!(checkpoint::load(&checkpoint::resolve(&out).unwrap(), &device).is_ok());
    assert!(fit_data::prepared::Dataset::load(&prep, Split::Test).is_ok());
}

#[test]
fn bench_step_prints_one_json_line() {
    let out = Command::new(env!("CARGO_BIN_EXE_fit-train")).args(["--bench-step", "--batch", "2", "--steps", "1", "--points", "64"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 1, "{text}");
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    for key in ["backend", "batch", "step_ms_median", "forward_ms_median", "peak_rss_mb"] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
    assert_eq!(v["batch"], 2);
    assert!(v["step_ms_median"].as_f64().unwrap() > 0.0);
}
