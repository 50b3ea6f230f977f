//! Evaluation through `fit-eval`: Table 1 and the prediction dump, the references (random,
//! oracle, Table 3), finished evaluations side by side, the refusals, the run's own frame, and
//! parallel prediction.

use fit_data::partnet::Split;
use fit_train::config::Config;

use crate::util::{RunExt, bin, copy_run, prepared, tiny, trained};

/// Table 1 printed and written as JSON, one dump line per sample; finished evaluations side by
/// side (`--compare`), and Fig. 3(a) refused for runs that are not its variants.
#[test]
fn fit_eval_prints_table_1_and_dumps_predictions() {
    let tmp = tempfile::tempdir().unwrap();
    let trained = trained("");
    let out = tmp.path().join("run");
    copy_run(&trained.run, &out);
    let dump = tmp.path().join("pred.jsonl");
    let eval = bin("fit-eval")
        .args(["--quiet", "--k", "1,2", "--config"])
        .arg(&trained.config)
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
    // Finished evaluations side by side.
    bin("fit-eval")
        .args(["--quiet", "--k", "1,2", "--baseline", "oracle", "--out"])
        .arg(tmp.path().join("oracle"))
        .arg("--config")
        .arg(&trained.config)
        .succeeds();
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
}

/// Fig. 2 (c) evaluates each ablation on the checkpoint's samples: the run against itself has
/// no sample it places right and the "ablation" wrong, which is said, and nothing is drawn; an
/// ablation not given as NAME=RUN is named.
#[test]
fn figure2c_evaluates_the_ablations_on_the_same_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let trained = trained("");
    let png = tmp.path().join("fig2c.png");
    let run = |ablation: String| {
        bin("fit-eval")
            .args(["--quiet", "--k", "1", "--toolkit", "original", "--out"])
            .arg(tmp.path().join("eval"))
            .arg("--force")
            .arg("--checkpoint")
            .arg(&trained.run)
            .arg("--figure2c")
            .arg(&png)
            .arg("--ablation")
            .arg(ablation)
            .fails()
    };
    let itself = run(format!("same={}", trained.run.display()));
    let msg = String::from_utf8_lossy(&itself.stderr);
    assert!(
        msg.contains("no sample that the checkpoint places right and every ablation"),
        "{msg}"
    );
    let bad = run(trained.run.display().to_string());
    let msg = String::from_utf8_lossy(&bad.stderr);
    assert!(msg.contains("expected NAME=RUN"), "{msg}");
    assert!(!png.exists());
}

/// The references run through the same code: Table 3 with random scores, the oracle (the right
/// parts at the ground-truth poses bound the metrics), and `--random-seed`, which reseeds the
/// random reference's scores only.
#[test]
fn references_run_through_the_same_code() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg_path = trained("").config;
    let t3 = bin("fit-eval")
        .args(["--quiet", "--table", "3", "--baseline", "random", "--out"])
        .arg(tmp.path().join("t3"))
        .arg("--config")
        .arg(&cfg_path)
        .succeeds();
    assert!(String::from_utf8_lossy(&t3.stdout).contains("original / identical"));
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
    // `--random-seed` (table.sh draws the reference per seed): the same samples and toolkits,
    // other scores; the config's eval.seed without it.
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
}

/// Refusals: bad k values name the value; other settings do not replace an earlier table
/// without --force (refused before evaluating); a --config with other data than the run's
/// prints both; a missing checkpoint is one line naming it. The table written stays as it was.
#[test]
fn fit_eval_refuses_bad_values_other_settings_and_missing_checkpoints() {
    let tmp = tempfile::tempdir().unwrap();
    let trained = trained("");
    let out = tmp.path().join("run");
    copy_run(&trained.run, &out);
    let eval_with = |extra: &[&str]| {
        let mut c = bin("fit-eval");
        c.args(["--quiet", "--checkpoint"]).arg(&out).args(extra);
        c
    };
    // Without --config the run's own config (data and evaluation settings) is used.
    eval_with(&["--k", "1,2"]).succeeds();
    let table_file = out.join("eval/table1-test.json");
    let before = std::fs::read_to_string(&table_file).unwrap();
    let stderr = |o: std::process::Output| String::from_utf8_lossy(&o.stderr).to_string();
    let zero = stderr(eval_with(&["--k", "0"]).fails());
    assert!(zero.contains("--k 0"), "{zero}");
    let many = stderr(eval_with(&["--k", "25"]).fails());
    assert!(
        many.contains("no test shape has more than 25 parts"),
        "{many}"
    );
    let refused = eval_with(&["--k", "1", "--toolkit", "original"]).fails();
    assert!(refused.stdout.is_empty(), "evaluated before refusing");
    let other = stderr(refused);
    assert!(other.contains("--force"), "{other}");
    assert_eq!(std::fs::read_to_string(&table_file).unwrap(), before);
    eval_with(&["--k", "1,2"]).succeeds();
    eval_with(&["--k", "1", "--toolkit", "original", "--force"]).succeeds();
    let elsewhere = tmp.path().join("elsewhere.toml");
    let moved = std::fs::read_to_string(&trained.config)
        .unwrap()
        .replace(&trained.prep.display().to_string(), "no/such/prep");
    std::fs::write(&elsewhere, moved).unwrap();
    let both = stderr(eval_with(&["--config", elsewhere.to_str().unwrap()]).fails());
    assert!(
        both.contains("no/such/prep") && both.contains("the run was trained on"),
        "{both}"
    );
    let replaced: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&table_file).unwrap()).unwrap();
    assert_eq!(replaced.as_array().unwrap().len(), 1);
    let bad = bin("fit-eval")
        .args(["--quiet", "--checkpoint", "/nonexistent/ck", "--config"])
        .arg(&trained.config)
        .fails();
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("/nonexistent/ck") && err.lines().count() == 1,
        "{err}"
    );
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

/// `fit-eval table`: a table's variants trained and put side by side; a second call reuses
/// them, and another table's variant of the same training is copied, not trained again.
#[test]
fn fit_eval_table_trains_reuses_and_copies_twins() {
    let tmp = tempfile::tempdir().unwrap();
    let trained = trained("");
    let out = tmp.path().join("tables");
    let table = |args: &[&str]| {
        let o = bin("fit-eval")
            .current_dir(crate::util::root())
            .arg("table")
            .args(args)
            .arg("--config")
            .arg(&trained.config)
            .arg("--out")
            .arg(&out)
            .succeeds();
        (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (stdout, stderr) = table(&["4", "--only", "concat-none,concat-both"]);
    assert!(
        stdout.contains("| concat-none | 1 | original |"),
        "{stdout}"
    );
    assert!(
        stdout.contains("| concat-both | 1 | original |"),
        "{stdout}"
    );
    assert!(
        stderr.contains("concat-encoder: left out (--only)"),
        "{stderr}"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("table4/meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["missing"], "concat-encoder,concat-memory");
    assert!(
        meta["command"]
            .as_str()
            .unwrap()
            .starts_with("fit-eval table 4 --only")
    );
    let variant: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("table4/concat-none/variant.json")).unwrap(),
    )
    .unwrap();
    assert!(variant["train_seconds"].as_u64().is_some(), "{variant}");
    // Again: nothing trained.
    let (again, stderr) = table(&["4", "--only", "concat-none,concat-both"]);
    assert!(
        stderr.contains("concat-none: finished earlier, reused"),
        "{stderr}"
    );
    assert_eq!(again, stdout);
    // Table 5's all-terms is Table 4's concat-both (the tiny config as is): copied.
    let (t5, stderr) = table(&["5", "--only", "all-terms"]);
    assert!(
        stderr.contains("all-terms: the same training as") && stderr.contains("its results copied"),
        "{stderr}"
    );
    assert!(t5.contains("| all-terms | 1 | original |"), "{t5}");
    assert!(!out.join("table5/all-terms/checkpoint").exists());
    // An unknown table names the known ones.
    let o = bin("fit-eval")
        .current_dir(crate::util::root())
        .args(["table", "9", "--config"])
        .arg(&trained.config)
        .fails();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no table '9'") && err.contains("3a"), "{err}");
}
