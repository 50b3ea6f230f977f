//! Running the workspace's binaries in tests (after ripgrep's `tests/util.rs`): a command for
//! each binary, and `succeeds` / `fails`, which run it and assert the exit status, showing the
//! binary's stderr when the assertion fails; `parameters`, a model's weights as numbers; and the
//! shared fixtures: procedural chairs prepared small, the tiny config, a fresh run's options.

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
