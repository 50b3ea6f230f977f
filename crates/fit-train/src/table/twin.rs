//! A finished run of the same training as a table's variant, so that its results are reused
//! instead of trained again: Table 4's `concat-both`, Table 5's `all-terms`, Table 6's
//! `multi-task` and Table 7's `layers-3` are Table 2's `fit` (the same config, the same seed).
//!
//! A candidate run folder is a twin of a variant when
//! - its `config.toml` parses to the variant's effective config in every setting but
//!   `train.out` and the evaluation's `eval.ks` and `eval.toolkits` (the other `[eval]`
//!   settings, its seed and batch size, choose and pad the test samples, so they count);
//! - it trained on the same devices (its `variant.json`'s `devices`, `cpu` when absent: two
//!   workers draw other dropout masks than one device);
//! - for its evaluation: its `eval/table1-test.json` has a row for every k and toolkit the
//!   table wants; for its weights (to evaluate again, as Table 3 scores Table 1's runs): a
//!   finished training (`variant.json`) with its checkpoints still there.

use std::path::{Path, PathBuf};

use crate::config::Config;
use crate::train::checkpoint;

/// What a twin is wanted for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Want {
    /// Its evaluation at the table's k values and toolkits, to copy.
    Evaluation,
    /// Its checkpoints, to evaluate again.
    Checkpoint,
}

/// The training a config describes: the config without the settings that do not change what
/// was trained or which test samples it is scored on.
pub fn training(config: &Config) -> Config {
    let mut c = config.clone();
    c.train.out = PathBuf::new();
    c.eval.ks.clear();
    c.eval.toolkits.clear();
    c
}

/// The devices a finished run trained on (`variant.json`'s `devices`; `cpu` without one).
pub fn devices_of(run: &Path) -> String {
    std::fs::read_to_string(run.join("variant.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get("devices")?.as_str().map(str::to_string))
        .unwrap_or_else(|| "cpu".into())
}

/// Whether `table` (a fit-eval `table1-*.json`) has a row for every `k` × `toolkit`.
pub fn covers(table: &Path, ks: &[usize], toolkits: &[String]) -> bool {
    let Ok(rows) = fit_data::io::read_json::<Vec<crate::eval::tables::Row>>(table) else {
        return false;
    };
    ks.iter().all(|&k| {
        toolkits
            .iter()
            .all(|t| rows.iter().any(|r| r.k == k && &r.group == t))
    })
}

/// The first of `candidates` that is a twin of `want` (its effective config) trained on
/// `devices`, for `what`; `skip` (the variant's own folder) is never one.
pub fn find(
    want: &Config,
    devices: &str,
    ks: &[usize],
    toolkits: &[String],
    what: Want,
    skip: &Path,
    candidates: &[PathBuf],
) -> Option<PathBuf> {
    let want = training(want);
    let same_folder = |a: &Path| match (a.canonicalize(), skip.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == skip,
    };
    candidates
        .iter()
        .filter(|c| !same_folder(c) && c.join("config.toml").is_file())
        .filter(|c| match what {
            Want::Evaluation => covers(&c.join("eval/table1-test.json"), ks, toolkits),
            Want::Checkpoint => {
                c.join("variant.json").is_file() && !checkpoint::model_epochs(c).is_empty()
            }
        })
        .filter(|c| devices_of(c) == devices)
        // A run of an older config format does not parse, and is then no twin.
        .find(|c| Config::load(&c.join("config.toml")).is_ok_and(|cfg| training(&cfg) == want))
        .cloned()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tiny config with `sets` applied, trained into `out`.
    fn config(out: &str, sets: &[&str]) -> (Config, String) {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let text = std::fs::read_to_string(root.join("configs/tiny.toml")).unwrap();
        let mut all: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        all.push(format!("train.out={out:?}"));
        Config::parse_with_overrides(&text, Path::new("tiny.toml"), &all).unwrap()
    }

    /// A finished run folder: its config, a variant.json, an evaluation at `ks` × original,
    /// and a checkpoint file when `checkpoint`.
    fn finished(
        dir: &Path,
        name: &str,
        sets: &[&str],
        devices: &str,
        ks: &[usize],
        checkpoint: bool,
    ) -> PathBuf {
        let run = dir.join(name);
        std::fs::create_dir_all(run.join("eval")).unwrap();
        let (_, text) = config(run.to_str().unwrap(), sets);
        std::fs::write(run.join("config.toml"), text).unwrap();
        std::fs::write(
            run.join("variant.json"),
            format!("{{\"variant\": \"{name}\", \"devices\": \"{devices}\"}}"),
        )
        .unwrap();
        let rows: Vec<crate::eval::tables::Row> = ks
            .iter()
            .map(|&k| crate::eval::tables::Row {
                k,
                group: "original".into(),
                proportion: 1.0,
                summary: Default::default(),
                ci95: Default::default(),
            })
            .collect();
        std::fs::write(
            run.join("eval/table1-test.json"),
            serde_json::to_string(&rows).unwrap(),
        )
        .unwrap();
        if checkpoint {
            std::fs::create_dir_all(checkpoint::dir(&run)).unwrap();
            std::fs::write(checkpoint::file(&run, "model", 2), "").unwrap();
        }
        run
    }

    #[test]
    fn the_same_training_elsewhere_is_a_twin_and_other_settings_are_not() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let plain = finished(dir, "plain", &[], "cpu", &[1, 2], false);
        let other = finished(dir, "other", &["loss.shape=0"], "cpu", &[1, 2], false);
        let two = finished(dir, "two-workers", &[], "cpu:0,cpu:1", &[1, 2], false);
        let all = [other.clone(), two.clone(), plain.clone()];
        let toolkits = ["original".to_string()];
        let me = dir.join("me");
        // Another folder and other k / toolkits settings in the config: still the same training.
        let (want, _) = config(me.to_str().unwrap(), &["eval.ks=[3]"]);
        let found = find(&want, "cpu", &[1], &toolkits, Want::Evaluation, &me, &all);
        assert_eq!(found, Some(plain.clone()));
        // Its evaluation must cover the table's k values.
        assert_eq!(
            find(
                &want,
                "cpu",
                &[1, 3],
                &toolkits,
                Want::Evaluation,
                &me,
                &all
            ),
            None
        );
        // Another evaluation seed is another set of test samples.
        let (seeded, _) = config(me.to_str().unwrap(), &["eval.seed=9"]);
        assert_eq!(
            find(&seeded, "cpu", &[1], &toolkits, Want::Evaluation, &me, &all),
            None
        );
        // Other devices, another loss weight: not twins.
        let (shape0, _) = config(me.to_str().unwrap(), &["loss.shape=0"]);
        assert_eq!(
            find(&shape0, "cpu", &[1], &toolkits, Want::Evaluation, &me, &all),
            Some(other)
        );
        assert_eq!(
            find(
                &want,
                "cpu:0,cpu:1",
                &[1],
                &toolkits,
                Want::Evaluation,
                &me,
                &all
            ),
            Some(two)
        );
        // A folder is never its own twin.
        assert_eq!(
            find(
                &want,
                "cpu",
                &[1],
                &toolkits,
                Want::Evaluation,
                &plain,
                &all
            ),
            None
        );
    }

    #[test]
    fn for_its_weights_a_twin_needs_its_checkpoints() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path();
        let kept = finished(dir, "kept", &[], "cpu", &[1], false);
        let me = dir.join("me");
        let (want, _) = config(me.to_str().unwrap(), &[]);
        let toolkits = ["original".to_string()];
        let candidates = [kept.clone()];
        assert_eq!(
            find(
                &want,
                "cpu",
                &[1],
                &toolkits,
                Want::Checkpoint,
                &me,
                &candidates
            ),
            None
        );
        let trained = finished(dir, "trained", &[], "cpu", &[1], true);
        let candidates = [kept, trained.clone()];
        assert_eq!(
            find(
                &want,
                "cpu",
                &[1],
                &toolkits,
                Want::Checkpoint,
                &me,
                &candidates
            ),
            Some(trained)
        );
    }

    #[test]
    fn a_run_of_an_older_config_format_is_no_twin() {
        let tmp = tempfile::tempdir().unwrap();
        let run = finished(tmp.path(), "old", &[], "cpu", &[1], false);
        std::fs::write(run.join("config.toml"), "[train]\nretired_key = 1\n").unwrap();
        let me = tmp.path().join("me");
        let (want, _) = config(me.to_str().unwrap(), &[]);
        let toolkits = ["original".to_string()];
        assert_eq!(
            find(&want, "cpu", &[1], &toolkits, Want::Evaluation, &me, &[run]),
            None
        );
    }
}
