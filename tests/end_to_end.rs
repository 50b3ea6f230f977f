//! End-to-end tests of the binaries and the training engine on procedural data:
//! synth → prepare → fit-train → fit-eval, resume, a non-finite loss, and every shipped config.

use std::path::{Path, PathBuf};

use fit_data::partnet::Split;
use fit_train::config::Config;
use fit_train::train::checkpoint;
use fit_train::train::engine::{RunOptions, train};

mod util;
use util::{RunExt, bin, fresh_run, parameters, prepared, root, tiny};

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

#[test]
fn binaries_train_and_print_table_1() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let out = tmp.path().join("run");
    let (_, text) = tiny(&prep, &out, "");
    let cfg_path = tmp.path().join("tiny.toml");
    std::fs::write(&cfg_path, text).unwrap();
    bin("fit-train")
        .args(["--quiet", "--config"])
        .arg(&cfg_path)
        .succeeds();
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header + 2 epochs:\n{csv}");
    let png = image::open(out.join("curves.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1100, 440));
    let inked = png.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        inked > 2000,
        "the curves image is nearly blank ({inked} pixels drawn)"
    );
    let dump = tmp.path().join("pred.jsonl");
    let eval = bin("fit-eval")
        .args(["--quiet", "--k", "1,2", "--config"])
        .arg(&cfg_path)
        .arg("--checkpoint")
        .arg(&out)
        .arg("--dump-predictions")
        .arg(&dump)
        .succeeds();
    let table = String::from_utf8_lossy(&eval.stdout);
    for needle in [
        "| k | toolkit | MA ↑ | SCD ↓ | SCD added ↓ | PA ↑ | CA ↑ | samples | ± 95 % MA / PA |",
        "| 1 | blended |",
        "| 2 | original |",
    ] {
        assert!(table.contains(needle), "missing {needle:?} in\n{table}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval/table1-test.json")).unwrap())
            .unwrap();
    assert_eq!(json.as_array().unwrap().len(), 4);
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&dump)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(!lines.is_empty());
    for l in &lines {
        for key in [
            "shape", "k", "missing", "toolkit", "scores", "selected", "poses", "metrics",
        ] {
            assert!(l.get(key).is_some(), "no {key} in {l}");
        }
        let k = l["k"].as_u64().unwrap() as usize;
        assert_eq!(l["selected"].as_array().unwrap().len(), k);
        assert_eq!(l["poses"].as_array().unwrap().len(), k);
        assert_eq!(
            l["scores"].as_array().unwrap().len(),
            l["toolkit"].as_array().unwrap().len()
        );
    }
    // Table 3 and the random reference run through the same code.
    let t3 = bin("fit-eval")
        .args(["--quiet", "--table", "3", "--baseline", "random", "--out"])
        .arg(tmp.path().join("t3"))
        .arg("--config")
        .arg(&cfg_path)
        .succeeds();
    assert!(String::from_utf8_lossy(&t3.stdout).contains("original / identical"));
    // The oracle bounds the metrics: the right parts at the ground-truth poses.
    let oracle = bin("fit-eval")
        .args(["--quiet", "--k", "1,2", "--baseline", "oracle", "--out"])
        .arg(tmp.path().join("oracle"))
        .arg("--config")
        .arg(&cfg_path)
        .succeeds();
    let table = String::from_utf8_lossy(&oracle.stdout);
    for row in [
        "| 1 | original | 100.00 | 0.0000 | 0.0000 | 100.00 |",
        "| 2 | blended | 100.00 | 0.0000 | 0.0000 | 100.00 |",
    ] {
        assert!(table.contains(row), "missing {row:?} in\n{table}");
    }
    // `--random-seed` reseeds the random reference's scores only (table.sh draws it per seed):
    // the same samples and toolkits, other scores; the config's eval.seed without it.
    let random_dump = |name: &str, extra: &[&str]| -> Vec<serde_json::Value> {
        let file = tmp.path().join(format!("{name}.jsonl"));
        bin("fit-eval")
            .args(["--quiet", "--baseline", "random", "--k", "1"])
            .args(["--toolkit", "original"])
            .args(extra)
            .arg("--out")
            .arg(tmp.path().join(name))
            .arg("--config")
            .arg(&cfg_path)
            .arg("--dump-predictions")
            .arg(&file)
            .succeeds();
        std::fs::read_to_string(&file)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    let by_config = random_dump("random-config", &[]);
    let seed0 = random_dump("random-seed0", &["--random-seed", "0"]);
    let seed1 = random_dump("random-seed1", &["--random-seed", "1"]);
    assert_eq!(by_config, seed0, "the tiny config's eval.seed is 0");
    assert_eq!(seed0.len(), seed1.len());
    for (a, b) in seed0.iter().zip(&seed1) {
        for key in ["shape", "missing", "toolkit"] {
            assert_eq!(a[key], b[key], "{key} changed with the random seed");
        }
    }
    assert!(
        seed0
            .iter()
            .zip(&seed1)
            .any(|(a, b)| a["scores"] != b["scores"])
    );
    let refused = bin("fit-eval")
        .args([
            "--quiet",
            "--baseline",
            "oracle",
            "--random-seed",
            "1",
            "--config",
        ])
        .arg(&cfg_path)
        .fails();
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--random-seed"));
    // Finished evaluations side by side.
    let cmp = bin("fit-eval")
        .args(["--out"])
        .arg(tmp.path().join("cmp"))
        .arg("--compare")
        .arg(&out)
        .arg(tmp.path().join("oracle/table1-test.json"))
        .succeeds();
    let table = String::from_utf8_lossy(&cmp.stdout);
    assert!(
        table.contains("| run | k | toolkit |")
            && table.contains("| run | 1 | original |")
            && table.contains("| oracle | 1 | original | 100.00 |"),
        "{table}"
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("cmp/compare-table1-test.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 4 + 4
    );
    // Fig. 3(a) is drawn from table.sh 3a's variants only: other runs are refused, naming the
    // file, and nothing is written.
    let fig = tmp.path().join("fig3a.png");
    let refused = bin("fit-eval")
        .arg("--compare")
        .arg(&out)
        .arg("--fig3a")
        .arg(&fig)
        .fails();
    let msg = String::from_utf8_lossy(&refused.stderr);
    assert!(
        msg.contains("fig3a.png") && msg.contains("no run is a Fig. 3(a) variant"),
        "{msg}"
    );
    assert!(!fig.exists());
    // Bad k values fail naming the value, and the table already written stays as it was.
    let table_file = out.join("eval/table1-test.json");
    let before = std::fs::read_to_string(&table_file).unwrap();
    let eval_with = |extra: &[&str]| {
        let mut c = bin("fit-eval");
        c.args(["--quiet", "--checkpoint"]).arg(&out).args(extra);
        c
    };
    let stderr = |o: std::process::Output| String::from_utf8_lossy(&o.stderr).to_string();
    let zero = stderr(eval_with(&["--k", "0"]).fails());
    assert!(zero.contains("--k 0"), "{zero}");
    let many = stderr(eval_with(&["--k", "25"]).fails());
    assert!(
        many.contains("no test shape has more than 25 parts"),
        "{many}"
    );
    // Other settings do not replace the earlier table without --force; without --config the
    // run's own config (data and evaluation settings) is used.
    // The refusal comes before the evaluation: no table is printed.
    let refused = eval_with(&["--k", "1", "--toolkit", "original"]).fails();
    assert!(refused.stdout.is_empty(), "evaluated before refusing");
    let other = stderr(refused);
    assert!(other.contains("--force"), "{other}");
    assert_eq!(std::fs::read_to_string(&table_file).unwrap(), before);
    eval_with(&["--k", "1,2"]).succeeds();
    eval_with(&["--k", "1", "--toolkit", "original", "--force"]).succeeds();
    // A --config with other data than the run's: both locations are printed.
    let elsewhere = tmp.path().join("elsewhere.toml");
    let moved = std::fs::read_to_string(&cfg_path)
        .unwrap()
        .replace(&prep.display().to_string(), "no/such/prep");
    std::fs::write(&elsewhere, moved).unwrap();
    let both = stderr(eval_with(&["--config", elsewhere.to_str().unwrap()]).fails());
    assert!(
        both.contains("no/such/prep") && both.contains("the run was trained on"),
        "{both}"
    );
    let replaced: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&table_file).unwrap()).unwrap();
    assert_eq!(replaced.as_array().unwrap().len(), 1);
    // Bad input: a missing checkpoint is a one-line error naming it.
    let bad = bin("fit-eval")
        .args(["--quiet", "--checkpoint", "/nonexistent/ck", "--config"])
        .arg(&cfg_path)
        .fails();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("/nonexistent/ck") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn resumed_run_equals_uninterrupted_run() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let devices = std::slice::from_ref(&device);
    let (a_cfg, a_text) = tiny(&prep, &tmp.path().join("a"), "");
    let a = train(&a_cfg, &a_text, devices, &fresh_run()).unwrap();
    let (b_cfg, b_text) = tiny(&prep, &tmp.path().join("b"), "");
    train(
        &b_cfg,
        &b_text,
        devices,
        &RunOptions {
            stop_after: 1,
            ..fresh_run()
        },
    )
    .unwrap();
    assert_eq!(checkpoint::latest_complete(&tmp.path().join("b")), Some(1));
    // Leftovers of a killed epoch (a lone record, partial logs) do not survive the resume.
    let stale = checkpoint::file(&tmp.path().join("b"), "model", 9);
    std::fs::write(&stale, b"stale").unwrap();
    std::fs::create_dir_all(tmp.path().join("b/valid/epoch-2")).unwrap();
    std::fs::write(tmp.path().join("b/valid/epoch-2/val_ma.log"), "0.0,1\n").unwrap();
    let b = train(
        &b_cfg,
        &b_text,
        devices,
        &RunOptions {
            resume: true,
            ..fresh_run()
        },
    )
    .unwrap();
    assert!(!stale.exists());
    assert_eq!(a.epochs.len(), 2);
    assert_eq!(b.epochs.len(), 2);
    for (x, y) in a.epochs.iter().zip(&b.epochs) {
        // scd_added and scd_l1 are not tracked per epoch (NaN on both sides, and NaN ≠ NaN).
        for v in [&x.val, &y.val] {
            assert!(v.scd_added.is_nan() && v.scd_l1.is_nan());
        }
        let untracked = |v: &fit_train::eval::metrics::Summary| fit_train::eval::metrics::Summary {
            scd_added: 0.0,
            scd_l1: 0.0,
            ..*v
        };
        let (xv, yv) = (untracked(&x.val), untracked(&y.val));
        assert_eq!((x.epoch, x.loss, xv), (y.epoch, y.loss, yv));
    }
    let last = |run: &Path| {
        checkpoint::load(
            &checkpoint::resolve(&checkpoint::file(run, "model", 2)).unwrap(),
            &device,
        )
        .unwrap()
    };
    assert_eq!(parameters(&last(&a.out)), parameters(&last(&b.out)));
    // Only the last epoch and the best one are kept, each with all three records.
    for run in [&a.out, &b.out] {
        let best = checkpoint::best(run).unwrap();
        let mut kept = checkpoint::model_epochs(run);
        kept.dedup();
        assert!(
            kept.contains(&2) && kept.contains(&best) && kept.len() <= 2,
            "{kept:?}"
        );
        for kind in ["model", "optim", "scheduler"] {
            assert!(checkpoint::file(run, kind, 2).is_file(), "{kind}-2.bpk");
        }
    }
}

#[test]
fn the_thread_count_does_not_change_the_numbers() {
    // `scripts/table.sh --jobs N` trains N variants side by side, each with rayon's pool cut
    // to cores / N: the same config must give the same run on a pool of any size.
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let device = fit_train::device::parse("cpu").unwrap();
    let run = |threads: &str| {
        let out = tmp.path().join(format!("threads-{threads}"));
        let (_, text) = tiny(&prep, &out, "");
        let cfg_path = tmp.path().join(format!("tiny-{threads}.toml"));
        std::fs::write(&cfg_path, text).unwrap();
        bin("fit-train")
            .env("RAYON_NUM_THREADS", threads)
            .args(["--quiet", "--config"])
            .arg(&cfg_path)
            .succeeds();
        // Every column of metrics.csv but the epoch's wall-clock seconds.
        let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let seconds = csv
            .lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "seconds")
            .unwrap();
        let rows: Vec<Vec<String>> = csv
            .lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|&(i, _)| i != seconds)
                    .map(|(_, c)| c.to_string())
                    .collect()
            })
            .collect();
        let model = checkpoint::load(
            &checkpoint::resolve(&checkpoint::file(&out, "model", 2)).unwrap(),
            &device,
        )
        .unwrap();
        (rows, parameters(&model))
    };
    let (one, three) = (run("1"), run("3"));
    assert_eq!(one.0.len(), 3, "header + 2 epochs: {:?}", one.0);
    assert_eq!(one.0, three.0);
    assert_eq!(one.1, three.1);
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
fn bench_step(extra: &[&str]) -> serde_json::Value {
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

/// The tiny config without dropout (so runs on several workers of one CPU device, which share
/// its random generator, are deterministic too).
fn tiny_no_dropout(prep: &Path, out: &Path) -> (Config, String) {
    let (_, text) = tiny(prep, out, "");
    let text = text.replace("head_hidden = 32", "head_hidden = 32\ndropout = 0.0");
    (Config::parse(&text, Path::new("tiny.toml")).unwrap(), text)
}

/// Held by the tests that train on two CPU workers, so that two such trainings never run at
/// once in this process: together they disturbed each other (3 of 10 runs of the pair failed;
/// the dropout test alone passed 6 of 6 beside another process's load; seeding the weights'
/// initialisation under a lock, `checkpoint::trainee`, did not cure it). The binaries train one
/// run per process; the state the two share is not found yet.
static TWO_WORKERS: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn two_cpu_devices_follow_the_single_device_loss_curve() {
    let _one_at_a_time = TWO_WORKERS.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let cpu = fit_train::device::parse("cpu").unwrap();
    let opts = fresh_run();
    let (one_cfg, one_text) = tiny_no_dropout(&prep, &tmp.path().join("one"));
    let one = train(&one_cfg, &one_text, std::slice::from_ref(&cpu), &opts).unwrap();
    let (two_cfg, two_text) = tiny_no_dropout(&prep, &tmp.path().join("two"));
    let two = train(
        &two_cfg,
        &two_text,
        &fit_train::device::parse_list("cpu:0,cpu:1").unwrap(),
        &opts,
    )
    .unwrap();
    assert_eq!(one.epochs.len(), 2);
    assert_eq!(two.epochs.len(), 2);
    // Same global batches, each device takes half of every batch and the halves' gradients
    // (weighted 1/2 each) are summed: the curve matches up to the per-half normalisation of
    // the loss terms and float summation order.
    for (a, b) in one.epochs.iter().zip(&two.epochs) {
        let rel = (a.loss.total - b.loss.total).abs() / a.loss.total.abs();
        assert!(
            rel < 0.05,
            "epoch {}: one device {:?}, two devices {:?}",
            a.epoch,
            a.loss,
            b.loss
        );
    }
    // The first step starts from the same weights on the same samples.
    assert!(two.epochs[0].loss.total.is_finite());
}

#[test]
fn two_cpu_devices_with_dropout_repeat_exactly() {
    // The two workers step at once; each must still draw the same dropout masks for the same
    // step in every launch (with the CPU backend's one generator per process they did not).
    let _one_at_a_time = TWO_WORKERS.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let opts = fresh_run();
    let devices = fit_train::device::parse_list("cpu:0,cpu:1").unwrap();
    let run = |name: &str| {
        let (_, text) = tiny(&prep, &tmp.path().join(name), "");
        assert!(
            !text.contains("dropout = 0.0"),
            "the tiny config trains with dropout"
        );
        let cfg = Config::parse(&text, Path::new("tiny.toml")).unwrap();
        train(&cfg, &text, &devices, &opts).unwrap().epochs
    };
    let (a, b) = (run("a"), run("b"));
    assert_eq!(a.len(), 2);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.loss, y.loss, "epoch {}", x.epoch);
        assert_eq!(x.val.ma.to_bits(), y.val.ma.to_bits(), "epoch {}", x.epoch);
    }
}

/// CPU ↔ wgpu parity: the same weights (saved on the CPU, loaded on wgpu) and the same batch
/// through forward, loss and one AdamW step. Run by `.ci/run` with `--features wgpu`.
#[cfg(feature = "wgpu")]
#[test]
fn gpu_parity_forward_loss_and_step_match_the_cpu() {
    use burn::module::Module;
    use burn::optim::{AdamWConfig, GradientsParams};
    use fit_data::batch::Batch;
    use fit_model::FitInput;
    use fit_model::matcher::match_output;

    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let (cfg, text) = tiny_no_dropout(&prep, &tmp.path().join("run"));
    let data = fit_data::prepared::Dataset::load(&prep, Split::Train).unwrap();
    let plan = fit_train::train::loader::TrainPlan {
        batch_size: 4,
        draw: fit_data::toolkit::TrainingDraw::paper(2, 6),
        seed: 3,
        classes: fit_data::batch::ClassScope::Joint,
        frame: fit_data::frame::Frame::Shape,
        augment: Default::default(),
    };
    let samples = fit_train::train::loader::batch_samples(&data.shapes, &plan, 1, 0, &[0, 1, 2, 3]);
    let batch = Batch::collate(&data.shapes, &samples);

    // A checkpoint written on the CPU ...
    let cpu = fit_train::device::parse("cpu").unwrap().autodiff();
    let validation = fit_train::train::trainee::Validation {
        batch: 8,
        ..Default::default()
    };
    let trainee =
        fit_train::train::checkpoint::trainee(&cfg.model, &cfg.loss, validation, &cpu, Some(7))
            .unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(fit_train::train::checkpoint::dir(&run)).unwrap();
    std::fs::write(run.join("config.toml"), &text).unwrap();
    trainee
        .clone()
        .into_record()
        .save(fit_train::train::checkpoint::file(&run, "model", 1))
        .unwrap();
    let resolved = fit_train::train::checkpoint::resolve(&run).unwrap();

    // ... loads on wgpu; both take one step on the same batch with the same matching.
    let gpu = fit_train::device::parse("wgpu").unwrap().autodiff();
    let matches = match_output(
        &batch,
        &trainee.fit.forward(&FitInput::from_batch(&batch, &cpu)),
        cfg.loss.match_points,
    );
    let step = |fit: fit_model::Model, device: &burn::prelude::Device| {
        let out = fit.forward(&FitInput::from_batch(&batch, device));
        let (logits, poses) = (host(out.logits.clone()), host(out.poses.clone()));
        let loss = cfg.loss.forward(&out, &batch, &matches);
        let grads = GradientsParams::from_grads(loss.total.backward(), &fit);
        let fit = AdamWConfig::new().init().step(1e-3, fit, grads);
        (logits, poses, loss.terms, parameters(&fit.valid()))
    };
    let (l_cpu, p_cpu, t_cpu, w_cpu) = step(
        fit_train::train::checkpoint::load(&resolved, &cpu).unwrap(),
        &cpu,
    );
    let (l_gpu, p_gpu, t_gpu, w_gpu) = step(
        fit_train::train::checkpoint::load(&resolved, &gpu).unwrap(),
        &gpu,
    );
    let close = |what: &str, a: &[f32], b: &[f32], tol: f32| {
        assert_eq!(a.len(), b.len(), "{what}");
        let worst = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs() / (1.0 + x.abs()))
            .fold(0.0f32, f32::max);
        assert!(
            worst < tol,
            "{what}: worst relative difference {worst} ≥ {tol}"
        );
    };
    close("logits", &l_cpu, &l_gpu, 1e-3);
    close("poses", &p_cpu, &p_gpu, 1e-3);
    close("updated weights", &w_cpu, &w_gpu, 1e-3);
    let rel = (t_cpu.total - t_gpu.total).abs() / t_cpu.total.abs();
    assert!(rel < 1e-3, "loss: cpu {t_cpu:?} gpu {t_gpu:?}");
}

/// The GPU nearest-neighbour kernel (`fit_model::nearest`) against the CPU's k-d tree: the same
/// indices for random clouds (distinct distances, so no ties), over more than one cube of
/// threads and rows of different sizes; and `chamfer_nn` with padding masks gives the CPU's
/// value on wgpu.
#[cfg(feature = "wgpu")]
#[test]
fn gpu_parity_nearest_indices_equal_the_kd_tree() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (b, n, m) = (3, 700, 450);
    let from: Vec<f32> = (0..b * n * 3).map(|_| rng.random::<f32>()).collect();
    let to: Vec<f32> = (0..b * m * 3).map(|_| rng.random::<f32>()).collect();
    let gpu = fit_train::device::parse("wgpu").unwrap();
    let t = |v: &[f32], rows: usize, device: &burn::prelude::Device| {
        burn::prelude::Tensor::<3>::from_data(
            burn::tensor::TensorData::new(v.to_vec(), [b, rows, 3]),
            device,
        )
    };
    let idx: Vec<i64> = fit_model::nearest::nearest_indices(t(&from, n, &gpu), t(&to, m, &gpu))
        .into_data()
        .convert::<i64>()
        .try_to_vec()
        .unwrap();
    assert_eq!(idx.len(), b * n);
    for bi in 0..b {
        let pts: Vec<fit_data::Point> = (0..m)
            .map(|j| {
                let o = (bi * m + j) * 3;
                [to[o], to[o + 1], to[o + 2]]
            })
            .collect();
        let tree = fit_data::nn::NearestIndex::new(&pts);
        for i in 0..n {
            let o = (bi * n + i) * 3;
            let (want, _) = tree.nearest(&[from[o], from[o + 1], from[o + 2]]).unwrap();
            assert_eq!(idx[bi * n + i], want as i64, "row {bi} point {i}");
        }
    }
    // Through chamfer_nn, with padding on both sides (and one row with no valid target).
    let mut fv = vec![true; b * n];
    let mut tv = vec![true; b * m];
    fv[n - 100..n].iter_mut().for_each(|v| *v = false);
    tv[m + 7..m + 300].iter_mut().for_each(|v| *v = false);
    tv[2 * m..].iter_mut().for_each(|v| *v = false);
    let cpu = fit_train::device::parse("cpu").unwrap();
    let on = |device: &burn::prelude::Device| {
        host(fit_model::chamfer::chamfer_nn(
            t(&from, n, device),
            &fv,
            t(&to, m, device),
            &tv,
        ))
    };
    let (c, g) = (on(&cpu), on(&gpu));
    assert_eq!(c.len(), b);
    assert_eq!(c[2], 0.0);
    for (x, y) in c.iter().zip(&g) {
        assert!(
            (x - y).abs() <= 1e-5 * (1.0 + x.abs()),
            "cpu {c:?} gpu {g:?}"
        );
    }
}

/// `fit-train --bench-step --device wgpu` runs through (a smoke run on CI's software Vulkan,
/// not a timing).
#[cfg(feature = "wgpu")]
#[test]
fn gpu_parity_bench_step_runs_on_wgpu() {
    let v = bench_step(&["--device", "wgpu"]);
    assert!(v["step_ms_median"].as_f64().unwrap() > 0.0, "{v}");
}

#[cfg(feature = "wgpu")]
fn host<const D: usize>(t: burn::prelude::Tensor<D>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec().unwrap()
}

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

#[test]
fn fit_complete_finishes_a_users_assembly_and_rejects_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let prep = prepared(dir);
    let run = dir.join("run");
    // In the given parts' frame, the one fit-complete normalises a user's assembly in.
    let (cfg, text) = tiny(&prep, &run, "frame = \"given\"");
    let cpu = fit_train::device::parse("cpu").unwrap();
    train(&cfg, &text, std::slice::from_ref(&cpu), &fresh_run()).unwrap();
    assert!(
        fit_train::eval::calibration::path(&run).is_file(),
        "training writes the --k auto threshold"
    );

    // The user's data: a chair in millimetres with one part taken out; the box holds that part
    // and three parts of another chair, each tossed to a random pose.
    let pn = dir.join("partnet");
    let mm = |m: &fit_data::mesh::TriMesh| {
        m.map_vertices(|p| [p[0] * 1000.0, p[1] * 1000.0, p[2] * 1000.0])
    };
    let mut parts = chair_parts(&pn, "100000");
    let removed = parts.remove(2);
    let partial: Vec<_> = parts.iter().map(|(n, m)| (n.clone(), mm(m))).collect();
    let other = chair_parts(&pn, "100001");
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

    let complete = |assembly: &Path, toolkit: &Path, k: &str, out: &Path| {
        bin("fit-complete")
            .args(["--quiet", "--k", k, "--checkpoint"])
            .arg(&run)
            .arg("--assembly")
            .arg(assembly)
            .arg("--toolkit")
            .arg(toolkit)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap()
    };
    for (k, added) in [("1", Some(1)), ("2", Some(2)), ("auto", None)] {
        let out = dir.join(format!("done-{k}"));
        let o = complete(&assembly, &box_, k, &out);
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
        assert_eq!(objects.len(), partial.len() + n);
        if let Some(a) = added {
            assert_eq!(n, a);
        } else {
            assert!(n >= 1 && report["threshold"].as_f64().is_some(), "{report}");
        }
        assert_eq!(report["scores"].as_array().unwrap().len(), toolkit.len());
        // Given parts come back unchanged, under their own names.
        for ((name, mesh), (n2, m2)) in partial.iter().zip(&objects) {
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
        let (src, placed) = (&toolkit[chosen].1, &objects[partial.len()].1);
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
    let toolkit_z = z_up(&toolkit);
    fit_data::mesh::write_obj_objects(&assembly_z, &z_up(&partial)).unwrap();
    fit_data::mesh::write_obj_objects(&box_z, &toolkit_z).unwrap();
    let out_z = dir.join("done-z");
    bin("fit-complete")
        .args(["--quiet", "--k", "1", "--up", "z", "--checkpoint"])
        .arg(&run)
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
    let (report_y, objects_y) = read(&dir.join("done-1"));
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
            box_.clone(),
            "1",
            vec!["empty.obj", "no parts"],
        ),
        (
            write("notobj.obj", "\u{89}PNG this is not a mesh\n"),
            box_.clone(),
            "1",
            vec!["notobj.obj", "no parts"],
        ),
        (
            write(
                "nofaces.obj",
                &format!("o seat\n{tri}o leg\nv 0 0 0\nv 1 0 0\n"),
            ),
            box_.clone(),
            "1",
            vec!["nofaces.obj", "'leg'", "no faces"],
        ),
        (
            write("nan.obj", "o seat\nv 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
            box_.clone(),
            "1",
            vec!["nan.obj", "'seat'", "non-finite"],
        ),
        (
            write("many.obj", &many),
            box_.clone(),
            "1",
            vec!["many.obj", "21 parts"],
        ),
        (
            assembly.clone(),
            box_.clone(),
            "5",
            vec!["parts.obj", "fewer than k = 5"],
        ),
    ];
    for (a, t, k, needles) in cases {
        let o = complete(&a, &t, k, &dir.join("bad"));
        assert!(!o.status.success(), "{} was accepted", a.display());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        for n in needles {
            assert!(err.contains(n), "{n:?} not in {err:?}");
        }
    }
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

/// A run trained in the given parts' frame (`train.frame = "given"`) is evaluated in that frame
/// by default; `--frame` picks the other one, and its tables get the frame in their name.
#[test]
fn given_frame_run_is_evaluated_in_its_own_frame_by_default() {
    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let out = tmp.path().join("given");
    let (_, text) = tiny(&prep, &out, "");
    let cfg_path = tmp.path().join("tiny.toml");
    std::fs::write(&cfg_path, text).unwrap();
    bin("fit-train")
        .args(["--quiet", "--set", "train.frame=\"given\"", "--config"])
        .arg(&cfg_path)
        .succeeds();
    let recorded = Config::load(&out.join("config.toml")).unwrap();
    assert_eq!(recorded.train.frame, fit_data::frame::Frame::Given);
    let eval = |extra: &[&str]| {
        bin("fit-eval")
            .args([
                "--quiet",
                "--k",
                "1",
                "--toolkit",
                "original",
                "--checkpoint",
            ])
            .arg(&out)
            .args(extra)
            .succeeds()
    };
    eval(&[]);
    eval(&["--frame", "shape"]);
    let mut tables: Vec<String> = std::fs::read_dir(out.join("eval"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    tables.sort();
    assert_eq!(tables, ["table1-test-shape.json", "table1-test.json"]);
}

/// Evaluation predicts its batches in parallel: the result is the one of predicting them one
/// after another, to the bit, in the samples' order.
#[test]
fn parallel_evaluation_equals_batch_by_batch_prediction() {
    use fit_data::toolkit::{ToolkitKind, eval_samples};
    use fit_train::eval::{Predictor, predict};

    let tmp = tempfile::tempdir().unwrap();
    let prep = prepared(tmp.path());
    let (cfg, _) = tiny(&prep, &tmp.path().join("run"), "");
    let data = fit_data::prepared::Dataset::load(&prep, Split::Test).unwrap();
    let device = fit_train::device::parse("cpu").unwrap();
    device.seed(4);
    let model = cfg.model.init(&device);
    let samples = eval_samples(&data.shapes, 1, ToolkitKind::Blended, 0);
    assert!(samples.len() > 6, "{} samples", samples.len());
    let predictor = Predictor::Model(&model, &device);
    let together = predict(&predictor, &data.shapes, &samples, 3);
    let one_by_one: Vec<_> = samples
        .chunks(3)
        .flat_map(|chunk| predict(&predictor, &data.shapes, chunk, 3))
        .collect();
    assert_eq!(together.len(), samples.len());
    for (a, b) in together.iter().zip(&one_by_one) {
        assert_eq!(a.0, b.0);
        let bits = |p: &[fit_data::geometry::Pose]| -> Vec<[f32; 7]> {
            p.iter().map(|q| q.to_array()).collect()
        };
        assert_eq!(bits(&a.1), bits(&b.1));
    }
}
