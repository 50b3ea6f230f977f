//! Running the workspace's binaries in tests (after ripgrep's `tests/util.rs`): a command for
//! each binary, and `succeeds` / `fails`, which run it and assert the exit status, showing the
//! binary's stderr when the assertion fails; `parameters`, a model's weights as numbers; and the
//! shared fixtures: procedural chairs prepared small, the tiny config, a fresh run's options,
//! and a tiny run trained once and shared by every test (and test binary) that only reads one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use fit_data::prepare::{PrepareOptions, prepare};
use fit_data::prepared::PrepareSettings;
use fit_train::config::Config;
use fit_train::train::engine::RunOptions;

/// A command for one of the workspace's binaries (`fit-train`, `fit-eval`, `fit-complete`).
pub fn bin(name: &str) -> Command {
    Command::new(match name {
        "fit-train" => env!("CARGO_BIN_EXE_fit-train"),
        "fit-eval" => env!("CARGO_BIN_EXE_fit-eval"),
        "fit-complete" => env!("CARGO_BIN_EXE_fit-complete"),
        other => panic!("no binary {other} in this workspace"),
    })
}

/// Runs a command and checks how it ended.
pub trait RunExt {
    /// Runs it, asserts a zero exit status (else panics with its stderr) and returns its output.
    fn succeeds(&mut self) -> Output;
    /// Runs it, asserts a non-zero exit status (else panics with its stdout) and returns its
    /// output.
    fn fails(&mut self) -> Output;
}

impl RunExt for Command {
    fn succeeds(&mut self) -> Output {
        let out = self.output().unwrap_or_else(|e| panic!("{self:?}: {e}"));
        assert!(
            out.status.success(),
            "{self:?} failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out
    }

    fn fails(&mut self) -> Output {
        let out = self.output().unwrap_or_else(|e| panic!("{self:?}: {e}"));
        assert!(
            !out.status.success(),
            "{self:?} succeeded:\n{}",
            String::from_utf8_lossy(&out.stdout)
        );
        out
    }
}

/// Every float parameter of a model, in visiting order: two models trained to the same point
/// are identical when these are.
pub fn parameters(model: &fit_model::Model) -> Vec<f32> {
    struct Collect(Vec<f32>);
    impl burn::module::ModuleVisitor for Collect {
        fn visit_float<const D: usize>(
            &mut self,
            param: &burn::module::Param<burn::tensor::Tensor<D>>,
        ) {
            self.0.extend(
                param
                    .val()
                    .into_data()
                    .convert::<f32>()
                    .try_to_vec::<f32>()
                    .unwrap_or_default(),
            );
        }
    }
    let mut c = Collect(Vec::new());
    burn::module::Module::visit(model, &mut c);
    c.0
}

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// 16 procedural chairs prepared with 64 points per part.
pub fn prepared(dir: &Path) -> PathBuf {
    let (pn, prep) = (dir.join("partnet"), dir.join("prep"));
    fit_data::synth::generate("chair", 16, 1, &pn).unwrap();
    let settings = PrepareSettings {
        points_per_part: 64,
        dense_points: 512,
        ..PrepareSettings::defaults()
    };
    prepare(&PrepareOptions {
        partnet: pn,
        category: "chair".into(),
        out: prep.clone(),
        split_dir: None,
        settings,
        force: false,
        progress: false,
    })
    .unwrap();
    prep
}

/// A fresh run without progress bars, to the end.
pub fn fresh_run() -> RunOptions {
    RunOptions {
        resume: false,
        allow_changes: false,
        progress: false,
        stop_after: 0,
        ddp: false,
    }
}

/// The tiny config pointed at `prep` and `out`, with extra TOML lines appended to [train].
pub fn tiny(prep: &Path, out: &Path, train_extra: &str) -> (Config, String) {
    let text = std::fs::read_to_string(root().join("configs/tiny.toml")).unwrap();
    let text = text
        .replace(
            "prep = \"runs/tiny/prep\"",
            &format!("prep = {:?}", prep.display().to_string()),
        )
        .replace(
            "out = \"runs/tiny/train\"",
            &format!("out = {:?}\n{train_extra}", out.display().to_string()),
        );
    (Config::parse(&text, Path::new("tiny.toml")).unwrap(), text)
}

/// A tiny run trained once and shared by the tests that only read one.
pub struct Trained {
    /// The procedural chairs in PartNet's layout (`fit_data::synth`, 16 shapes).
    pub partnet: PathBuf,
    /// Those chairs prepared (`prepared`).
    pub prep: PathBuf,
    /// The run folder `fit-train` wrote.
    pub run: PathBuf,
    /// The config it trained with (the tiny config pointed at `prep` and `run`).
    pub config: PathBuf,
}

/// `fit-train --config` of the tiny config (with `train_extra` lines added to [train]) on
/// `prepared` chairs, trained on first use and kept under `CARGO_TARGET_TMPDIR` for the later
/// tests and test binaries: nextest runs every test in a process of its own, and a file lock
/// makes the first caller train while the others wait. The folder is named by a hash of what
/// made it (the fit-train binary's size and time, configs/tiny.toml, this file and the extra
/// lines), so a rebuild trains it anew; folders older than a day are removed. Read it, never
/// write into it (`fit-eval` without `--out` writes into the run: use `copy_run` first).
pub fn trained(train_extra: &str) -> Trained {
    use std::hash::{Hash, Hasher};
    let exe = std::fs::metadata(env!("CARGO_BIN_EXE_fit-train")).unwrap();
    let mut hash = std::collections::hash_map::DefaultHasher::new();
    (exe.len(), exe.modified().unwrap()).hash(&mut hash);
    std::fs::read(root().join("configs/tiny.toml"))
        .unwrap()
        .hash(&mut hash);
    (include_str!("mod.rs"), train_extra).hash(&mut hash);
    let base = Path::new(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(base).unwrap();
    let dir = base.join(format!("trained-{:016x}", hash.finish()));
    let lock = std::fs::File::create(base.join("trained.lock")).unwrap();
    lock.lock().unwrap();
    let trained = Trained {
        partnet: dir.join("partnet"),
        prep: dir.join("prep"),
        run: dir.join("run"),
        config: dir.join("tiny.toml"),
    };
    if !dir.join("done").is_file() {
        remove_stale(base, &dir);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        prepared(&dir);
        let (_, text) = tiny(&trained.prep, &trained.run, train_extra);
        std::fs::write(&trained.config, text).unwrap();
        bin("fit-train")
            .args(["--quiet", "--config"])
            .arg(&trained.config)
            .succeeds();
        std::fs::write(dir.join("done"), "").unwrap();
    }
    trained
}

/// Removes the shared runs (`trained-*` in `base`, but `keep`) finished over a day ago.
fn remove_stale(base: &Path, keep: &Path) {
    let day = std::time::Duration::from_secs(24 * 3600);
    for entry in std::fs::read_dir(base).unwrap().flatten() {
        let path = entry.path();
        let stale = std::fs::metadata(path.join("done"))
            .and_then(|m| m.modified())
            .is_ok_and(|t| t.elapsed().is_ok_and(|age| age > day));
        let name = entry.file_name();
        if stale && path != keep && name.to_string_lossy().starts_with("trained-") {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// A copy of a run folder (its files and subfolders) at `to`, for a test that writes into it.
pub fn copy_run(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let dest = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_run(&entry.path(), &dest);
        } else {
            std::fs::copy(entry.path(), dest).unwrap();
        }
    }
}

/// The tiny config without dropout (so runs on several workers of one CPU device, which share
/// its random generator, are deterministic too).
pub fn tiny_no_dropout(prep: &Path, out: &Path) -> (Config, String) {
    let (_, text) = tiny(prep, out, "");
    let text = text.replace("head_hidden = 32", "head_hidden = 32\ndropout = 0.0");
    (Config::parse(&text, Path::new("tiny.toml")).unwrap(), text)
}
