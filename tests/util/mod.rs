//! Running the workspace's binaries in tests (after ripgrep's `tests/util.rs`): a command for
//! each binary, and `succeeds` / `fails`, which run it and assert the exit status, showing the
//! binary's stderr when the assertion fails; and `parameters`, a model's weights as numbers.

use std::process::{Command, Output};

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
