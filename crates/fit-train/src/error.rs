//! The library's error type: every failure of training, evaluation and completion that a user
//! can cause names what is wrong — the file, the config key or the `--set` assignment — in
//! one line. The binaries print it (with `anyhow` for their own context); the library itself
//! returns [`Error`].

use std::fmt::Display;
use std::path::{Path, PathBuf};

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A config file that cannot be read or parsed.
    #[error("{}: {problem}", file.display())]
    Config {
        /// The file (or `FILE with --set …`).
        file: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A config value that cannot be used.
    #[error(transparent)]
    Invalid(#[from] crate::config::InvalidValue),
    /// A `--set KEY=VALUE` assignment that cannot be applied.
    #[error("--set {assignment}: {message}")]
    Override {
        /// The assignment as given.
        assignment: String,
        /// Why it cannot be applied.
        message: String,
    },
    /// A checkpoint, run folder or model folder that cannot be used.
    #[error("{}: {problem}", path.display())]
    Checkpoint {
        /// The file or folder.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// No model folder of that name where `--model` looks.
    #[error(
        "no model '{name}' in {} (set FIT_MODELS=DIR or give --model PATH)",
        if looked.is_empty() { "any models folder".to_string() } else {
            looked.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        }
    )]
    ModelNotFound {
        /// The name asked for.
        name: String,
        /// The folders searched.
        looked: Vec<PathBuf>,
    },
    /// An option that cannot be used (or a missing one), named as typed.
    #[error("{option}: {problem}")]
    Usage {
        /// The option (`--k 0`).
        option: String,
        /// Why not.
        problem: String,
    },
    /// A user's input file (an assembly, a toolkit, a table, a picture to write).
    #[error("{}: {problem}", path.display())]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        problem: String,
    },
    /// Training stopped (a non-finite loss, a failed learner, no device).
    #[error("{}: {problem}", run.display())]
    Training {
        /// The run folder.
        run: PathBuf,
        /// Why it stopped.
        problem: String,
    },
    /// A device that cannot be used.
    #[error(transparent)]
    Device(#[from] crate::device::DeviceError),
    /// The data side (prepared folders, meshes, JSON).
    #[error(transparent)]
    Data(#[from] fit_data::DataError),
    /// An invalid `[model]` section.
    #[error(transparent)]
    Model(#[from] fit_model::ConfigError),
    /// A file-system operation (the context says on what).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// An error with what was being done when it happened. The inner error is part of the
    /// message, not an error source (as `fit_data::DataError::Io` keeps its cause), so a
    /// context chain (`anyhow`'s `{:#}`, which the binaries print) names it once.
    #[error("{context}: {cause}")]
    Context {
        /// What was being done.
        context: String,
        /// The error.
        cause: Box<Error>,
    },
}

impl Error {
    /// [`Error::Config`].
    pub fn config(file: impl AsRef<Path>, problem: impl Display) -> Error {
        Error::Config {
            file: file.as_ref().to_path_buf(),
            problem: problem.to_string(),
        }
    }

    /// [`Error::Checkpoint`].
    pub fn checkpoint(path: impl AsRef<Path>, problem: impl Display) -> Error {
        Error::Checkpoint {
            path: path.as_ref().to_path_buf(),
            problem: problem.to_string(),
        }
    }

    /// [`Error::Usage`].
    pub fn usage(option: impl Into<String>, problem: impl Into<String>) -> Error {
        Error::Usage {
            option: option.into(),
            problem: problem.into(),
        }
    }

    /// [`Error::Input`].
    pub fn input(path: impl AsRef<Path>, problem: impl Display) -> Error {
        Error::Input {
            path: path.as_ref().to_path_buf(),
            problem: problem.to_string(),
        }
    }

    /// [`Error::Training`].
    pub fn training(run: impl AsRef<Path>, problem: impl Display) -> Error {
        Error::Training {
            run: run.as_ref().to_path_buf(),
            problem: problem.to_string(),
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Adds what was being done to an error (as `anyhow::Context` does, typed).
pub trait ResultExt<T> {
    /// Wraps the error with `context`.
    fn context(self, context: impl Display) -> Result<T>;
    /// Wraps the error with a lazily built context.
    fn with_context<D: Display>(self, f: impl FnOnce() -> D) -> Result<T>;
}

impl<T, E: Into<Error>> ResultExt<T> for std::result::Result<T, E> {
    fn context(self, context: impl Display) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: context.to_string(),
            cause: Box::new(e.into()),
        })
    }

    fn with_context<D: Display>(self, f: impl FnOnce() -> D) -> Result<T> {
        self.map_err(|e| Error::Context {
            context: f().to_string(),
            cause: Box::new(e.into()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_reads_as_one_line() {
        let e: Result<()> = Err(Error::input("parts.obj", "no parts"));
        let e = e.context("completing partial.obj").unwrap_err();
        assert_eq!(e.to_string(), "completing partial.obj: parts.obj: no parts");
        let io: std::result::Result<(), std::io::Error> =
            Err(std::io::Error::new(std::io::ErrorKind::NotFound, "gone"));
        assert_eq!(
            io.with_context(|| "reading x").unwrap_err().to_string(),
            "reading x: gone"
        );
    }

    #[test]
    fn a_context_chain_names_the_cause_once() {
        // The binaries print `{:#}` of an anyhow error, which walks `source()`: a context whose
        // cause were also its source printed "…/manifest.json: No such file…" twice.
        let missing = fit_data::DataError::io(
            "prep/train/manifest.json",
            std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        );
        let e: Result<()> = Err(missing.into());
        let e = e.context("loading the training split").unwrap_err();
        let printed = format!("{:#}", anyhow::Error::from(e).context("training"));
        assert_eq!(
            printed,
            "training: loading the training split: prep/train/manifest.json: no such file"
        );
    }
}
