//! Training through `fit-train`: the printed config, every shipped config, the files a run
//! writes, a non-finite loss, the benchmarks, pose-only and baseline runs, the given frame's
//! batches, and the refusals.

use std::path::Path;

use fit_data::partnet::Split;
use fit_train::config::Config;
use fit_train::train::checkpoint;
use fit_train::train::engine::{RunOptions, train};

use crate::util::{RunExt, bin, fresh_run, prepared, root, tiny, trained};

/// `fit-train --print-config` (what `scripts/table.sh` compares to find a run of the same
/// training): a setting at its default prints as if left out, another value does not, the
/// text reads back, nothing is trained; and an error names its cause once.
#[test]
fn print_config_writes_every_default_and_trains_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("never");
    let print = |sets: &[&str]| {
        let mut cmd = bin("fit-train");
        cmd.current_dir(root())
            .args(["--config", "configs/tiny.toml", "--print-config"])
            .args(["--set", &format!("train.out={:?}", out.to_str().unwrap())]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        String::from_utf8(cmd.succeeds().stdout).unwrap()
    };
    let plain = print(&[]);
    assert!(plain.contains("pose_concat = \"both\""), "{plain}");
    assert_eq!(print(&["model.pose_concat=both"]), plain);
    assert_ne!(print(&["model.pose_concat=none"]), plain);
    Config::parse(&plain, Path::new("printed")).unwrap();
    assert!(!out.exists(), "--print-config made {}", out.display());
    let missing = bin("fit-train")
        .current_dir(root())
        .args(["--config", "configs/tiny.toml", "--quiet"])
        .args([
            "--set",
            &format!("data.prep={:?}", tmp.path().join("none").to_str().unwrap()),
        ])
        .args(["--set", &format!("train.out={:?}", out.to_str().unwrap())])
        .fails();
    let err = String::from_utf8_lossy(&missing.stderr).into_owned();
    assert_eq!(err.matches("manifest.json").count(), 1, "{err}");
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

/// A run's files: `metrics.csv` (a header and one row per epoch) and the curves it draws.
#[test]
fn fit_train_writes_metrics_and_curves() {
    let run = trained("").run;
    let csv = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header + 2 epochs:\n{csv}");
    let png = image::open(run.join("curves.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1100, 440));
    let inked = png.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        inked > 2000,
        "the curves image is nearly blank ({inked} pixels drawn)"
    );
}

#[test]
fn non_finite_loss_stops_and_keeps_the_last_good_checkpoint() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let devices = std::slice::from_ref(&device);
    let out = tmp.path().join("run");
    let (cfg, text) = tiny(&prep, &out, "");
    train(
        &cfg,
        &text,
        devices,
        &RunOptions {
            stop_after: 1,
            ..fresh_run()
        },
    )
    .unwrap();
    // Resume with an absurd learning rate: the weights blow up and the loss becomes NaN.
    let blown = text
        .replace("learning_rate = 1e-3", "learning_rate = 1e30")
        .replace("epochs = 2", "epochs = 4");
    let cfg = Config::parse(&blown, Path::new("blown.toml")).unwrap();
    let err = train(
        &cfg,
        &blown,
        devices,
        &RunOptions {
            resume: true,
            allow_changes: true,
            ..fresh_run()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("non-finite loss") && err.contains("last good checkpoint (epoch 1)"),
        "{err}"
    );
    assert_eq!(checkpoint::latest_complete(&out), Some(1));
    assert_eq!(checkpoint::model_epochs(&out), vec![1]);
    assert!(checkpoint::load(&checkpoint::resolve(&out).unwrap(), &device).is_ok());
    assert!(fit_data::prepared::Dataset::load(&prep, Split::Test).is_ok());
}

#[test]
fn bench_step_prints_one_json_line() {
    let v = bench_step(&[]);
    for key in [
        "backend",
        "batch",
        "step_ms_median",
        "forward_ms_median",
        "peak_rss_mb",
    ] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
    assert_eq!(v["batch"], 2);
    assert!(v["step_ms_median"].as_f64().unwrap() > 0.0);
}

/// `fit-train --bench-eval` times evaluation (every k = 1 sample of 16 eleven-part assemblies)
/// and prints one JSON line; the quickstart's model at 32 points a part keeps it small.
#[test]
fn bench_eval_prints_one_json_line() {
    let out = bin("fit-train")
        .args([
            "--bench-eval",
            "--steps",
            "1",
            "--points",
            "32",
            "--batch",
            "16",
        ])
        .arg("--config")
        .arg(root().join("configs/quickstart.toml"))
        .succeeds();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 1, "{text}");
    let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
    assert_eq!(v["assemblies"], 16 * 11, "{v}");
    assert_eq!(v["batch"], 16, "{v}");
    assert!(v["assemblies_per_s"].as_f64().unwrap() > 0.0, "{v}");
    for key in ["predict_ms_median", "score_ms_median", "peak_rss_mb"] {
        assert!(v.get(key).is_some(), "no {key} in {v}");
    }
}

/// `fit-train --bench-step` at a tiny size (2 assemblies, 64 points a part, one timed step) with
/// `extra` arguments: its one line of JSON.
pub(crate) fn bench_step(extra: &[&str]) -> serde_json::Value {
    let out = bin("fit-train")
        .args([
            "--bench-step",
            "--batch",
            "2",
            "--steps",
            "1",
            "--points",
            "64",
        ])
        .args(extra)
        .succeeds();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 1, "{text}");
    serde_json::from_str(text.trim()).unwrap()
}

#[test]
fn ddp_off_cuda_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let (cfg, text) = tiny(&prep, &tmp.path().join("run"), "");
    let devices = fit_train::device::parse_list("cpu:0,cpu:1").unwrap();
    let err = train(
        &cfg,
        &text,
        &devices,
        &RunOptions {
            ddp: true,
            ..fresh_run()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("--ddp") && err.contains("CUDA"), "{err}");
}

/// Table 6's "pose pred" row through the binaries: `--set` overrides make a pose-only run
/// (λ_c = 0, missing parts known); its config.toml records them, validation reports no MA and
/// keeps the epoch with the best PA, and fit-eval selects by the oracle (MA n/a).
#[test]
fn pose_only_run_with_known_parts_via_set() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let out = tmp.path().join("pose-only");
    let (_, text) = tiny(&prep, &out, "");
    let cfg_path = tmp.path().join("tiny.toml");
    std::fs::write(&cfg_path, text).unwrap();
    bin("fit-train")
        .args([
            "--quiet",
            "--set",
            "loss.classification=0",
            "--set",
            "eval.known_parts=true",
            "--config",
        ])
        .arg(&cfg_path)
        .succeeds();
    let recorded = Config::load(&out.join("config.toml")).unwrap();
    assert_eq!(recorded.loss.classification, 0.0);
    assert!(recorded.eval.known_parts);
    let rows = fit_train::train::run_log::read_rows(&out.join("metrics.csv"), usize::MAX);
    assert_eq!(rows.len(), 2);
    assert!(
        rows.iter()
            .all(|r| r.val.ma.is_nan() && r.val.pa.is_finite() && r.loss.classification == 0.0),
        "{rows:?}"
    );
    let best_pa = rows.iter().map(|r| r.val.pa).fold(f64::MIN, f64::max);
    let best = checkpoint::best(&out).unwrap();
    assert_eq!(
        rows.iter().find(|r| r.epoch == best).unwrap().val.pa,
        best_pa
    );

    let dump = tmp.path().join("pred.jsonl");
    let eval = bin("fit-eval")
        .args(["--quiet", "--k", "1", "--toolkit", "original", "--config"])
        .arg(&cfg_path)
        .arg("--checkpoint")
        .arg(&out)
        .arg("--dump-predictions")
        .arg(&dump)
        .succeeds();
    let table = String::from_utf8_lossy(&eval.stdout);
    assert!(table.contains("| 1 | original | n/a |"), "{table}");
    // The selection is the oracle's: with the original toolkit that is the missing part itself.
    for line in std::fs::read_to_string(&dump).unwrap().lines() {
        let l: serde_json::Value = serde_json::from_str(line).unwrap();
        let chosen = &l["toolkit"][l["selected"][0].as_u64().unwrap() as usize];
        assert_eq!(
            (chosen["shape"].as_str(), chosen["part"].as_u64()),
            (l["shape"].as_str(), l["missing"][0].as_u64()),
            "{l}"
        );
    }
    // The same run folder again: refused (the checkpoints stay), unless --force.
    let again = |extra: &[&str]| {
        let mut c = bin("fit-train");
        c.args(["--quiet", "--set", "loss.classification=0", "--set"])
            .arg("eval.known_parts=true")
            .args(extra)
            .arg("--config")
            .arg(&cfg_path);
        c
    };
    let refused = again(&[]).fails();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("already holds a run") && err.contains("--resume") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(checkpoint::best(&out), Some(best));
    // --force replaces the model, and with it the old model's evaluations (said so).
    assert!(out.join("eval").join("table1-test.json").is_file());
    let replaced = again(&["--force"]).succeeds();
    let err = String::from_utf8_lossy(&replaced.stderr);
    assert!(
        !out.join("eval").exists() && err.contains("evaluations of the replaced run"),
        "{err}"
    );
    // Resuming with a setting the run was not trained with is refused, naming it, unless
    // --allow-changes, which notes it in the run's config.toml.
    let changed = ["--resume", "--set", "loss.symmetry=0.5"];
    let refused = again(&changed).fails();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("loss.symmetry: 1.0 → 0.5") && err.contains("--allow-changes"),
        "{err}"
    );
    again(&[&changed[..], &["--allow-changes"]].concat()).succeeds();
    let recorded = std::fs::read_to_string(out.join("config.toml")).unwrap();
    assert!(
        recorded.starts_with("# resumed after epoch 2 with loss.symmetry: 1.0 → 0.5\n"),
        "{recorded}"
    );
    again(&["--resume", "--set", "loss.symmetry=0.5"]).succeeds();
    // A bad override is a one-line error naming it.
    let bad = bin("fit-train")
        .args(["--quiet", "--set", "loss.symetry=0", "--config"])
        .arg(&cfg_path)
        .fails();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("symetry") && err.contains("--set"), "{err}");
}

/// Table 2's learned baselines train and evaluate through the same binaries (`model.kind`),
/// and their checkpoints load back as the same kind.
#[test]
fn baselines_train_and_evaluate_through_the_same_binaries() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let (_, text) = tiny(&prep, &tmp.path().join("unused"), "");
    let cfg_path = tmp.path().join("tiny.toml");
    std::fs::write(&cfg_path, text).unwrap();
    for kind in ["global_feature", "complement", "dgl"] {
        let out = tmp.path().join(kind);
        bin("fit-train")
            .args(["--quiet", "--set", &format!("model.kind={kind}"), "--set"])
            .arg(format!("train.out={:?}", out.display().to_string()))
            .arg("--config")
            .arg(&cfg_path)
            .succeeds();
        let rows = fit_train::train::run_log::read_rows(&out.join("metrics.csv"), usize::MAX);
        assert_eq!(rows.len(), 2, "{kind}");
        assert!(
            rows.iter().all(|r| r.loss.total.is_finite()
                && r.loss.classification > 0.0
                && r.loss.shape > 0.0
                && r.val.ma.is_finite()),
            "{kind}: {rows:?}"
        );
        let resolved = checkpoint::resolve(&out).unwrap();
        let model = checkpoint::load(&resolved, &fit_train::device::parse("cpu").unwrap()).unwrap();
        let tag = match model.net {
            fit_model::Network::Fit(_) => "fit",
            fit_model::Network::GlobalFeature(_) => "global_feature",
            fit_model::Network::Complement(_) => "complement",
            fit_model::Network::Dgl(_) => "dgl",
        };
        assert_eq!(tag, kind);
        let eval = bin("fit-eval")
            .args(["--quiet", "--k", "1", "--toolkit", "original", "--config"])
            .arg(&cfg_path)
            .arg("--checkpoint")
            .arg(&out)
            .succeeds();
        assert!(
            String::from_utf8_lossy(&eval.stdout).contains("| 1 | original |"),
            "{kind}"
        );
    }
}

/// `train.frame = "given"`: the training loader shows each sample re-normalised by its given
/// parts' box. Checked against the same batch in the prepared frame: the given parts span a
/// unit diagonal about the origin, and every target and candidate is the prepared one moved
/// and scaled by that box (recomputed here from the prepared batch's own given points).
#[test]
fn given_frame_training_batches_are_the_prepared_ones_renormalised() {
    use burn::data::dataloader::DataLoader;
    use fit_data::frame::Frame;
    use fit_train::train::loader::{TrainLoader, TrainPlan};

    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let data = fit_data::prepared::Dataset::load(&prep, Split::Train).unwrap();
    let shapes = std::sync::Arc::new(data.shapes);
    let first = |frame| {
        let plan = TrainPlan {
            batch_size: 4,
            draw: fit_data::toolkit::TrainingDraw::paper(2, 6),
            seed: 3,
            classes: fit_data::batch::ClassScope::Joint,
            frame,
            augment: Default::default(),
        };
        let loader = TrainLoader::new(shapes.clone(), plan, 1, burn::train::Interrupter::new());
        let item = loader.iter().next().unwrap().unwrap();
        item.batch.unwrap()
    };
    let (shape, given) = (first(Frame::Shape), first(Frame::Given));
    assert_eq!((shape.size, shape.max_given), (given.size, given.max_given));
    let n = shape.points;
    let close = |a: f32, b: f32| (a - b).abs() < 1e-4 * (1.0 + a.abs().max(b.abs()));
    let mut rescaled = 0;
    for b in 0..shape.size {
        // The given parts' box in the prepared batch.
        let pts = |batch: &fit_data::batch::Batch| -> Vec<[f32; 3]> {
            (0..batch.max_given)
                .filter(|&g| batch.given_mask[b * batch.max_given + g] > 0.5)
                .flat_map(|g| (0..n).map(move |i| (g, i)))
                .map(|(g, i)| {
                    let o = ((b * batch.max_given + g) * n + i) * 3;
                    [
                        batch.given_points[o],
                        batch.given_points[o + 1],
                        batch.given_points[o + 2],
                    ]
                })
                .collect()
        };
        let box_of = |p: &[[f32; 3]]| {
            let lo: Vec<f32> = (0..3)
                .map(|a| p.iter().map(|q| q[a]).fold(f32::MAX, f32::min))
                .collect();
            let hi: Vec<f32> = (0..3)
                .map(|a| p.iter().map(|q| q[a]).fold(f32::MIN, f32::max))
                .collect();
            let centre: Vec<f32> = (0..3).map(|a| 0.5 * (lo[a] + hi[a])).collect();
            let diag = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f32>().sqrt();
            (centre, diag)
        };
        let (c, s) = box_of(&pts(&shape));
        let (c_given, s_given) = box_of(&pts(&given));
        assert!(c_given.iter().all(|v| v.abs() < 1e-4), "{c_given:?}");
        assert!(close(s_given, 1.0), "{s_given}");
        if (s - 1.0).abs() > 0.01 {
            rescaled += 1;
        }
        // Missing parts' poses: translation (t − c) / s, rotation unchanged; clouds / s.
        let real =
            (0..shape.max_missing).filter(|k| shape.missing_mask[b * shape.max_missing + k] > 0.5);
        for k in real {
            let o = (b * shape.max_missing + k) * 7;
            for (a, centre) in c.iter().enumerate() {
                let want = (shape.missing_poses[o + a] - centre) / s;
                assert!(close(given.missing_poses[o + a], want), "{b} {k} {a}");
            }
            for a in 3..7 {
                assert_eq!(given.missing_poses[o + a], shape.missing_poses[o + a]);
            }
        }
        let per = shape.max_candidates * n * 3;
        for i in b * per..(b + 1) * per {
            assert!(close(given.cand_points[i], shape.cand_points[i] / s));
        }
        assert_eq!(given.cand_correct, shape.cand_correct);
    }
    // The prepared frame is the complete shape's box, so the given parts' box differs.
    assert!(rescaled > 0, "no sample changed scale");
}
