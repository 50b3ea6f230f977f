//! Errors of the data crate. Every variant that concerns a file names it.

use std::path::PathBuf;

/// Result alias of this crate.
pub type Result<T, E = DataError> = std::result::Result<T, E>;

/// Everything that can go wrong while reading, preparing or writing data.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// An I/O error on a named file. The cause is part of the message (not a separate error
    /// source), so a context chain prints it once.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// A JSON file that cannot be parsed or does not have the expected structure.
    #[error("{}: invalid JSON: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh that cannot be used (missing, unreadable, empty, NaN, degenerate).
    #[error("{}: {problem}", path.display())]
    Mesh {
        /// The OBJ file.
        path: PathBuf,
        /// What is wrong.
        problem: MeshProblem,
    },
    /// A prepared `.npz` file that is missing arrays or has inconsistent shapes.
    #[error("{}: {message}", path.display())]
    Prepared {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A mesh file of another format (STL, PLY, glTF) that its reader rejects, or that uses
    /// a feature this project does not read (Draco or meshopt compression).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An invalid argument or configuration value.
    #[error("{0}")]
    Invalid(String),
}

/// What is wrong with a mesh.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MeshProblem {
    /// The file does not exist.
    #[error("mesh file is missing")]
    Missing,
    /// The OBJ parser rejected the file.
    #[error("cannot parse OBJ: {0}")]
    Unreadable(String),
    /// No vertices or no faces.
    #[error("mesh has no faces")]
    Empty,
    /// A coordinate is NaN or infinite.
    #[error("mesh has a non-finite (NaN or infinite) coordinate")]
    NonFinite,
    /// Coordinates so large that the bounding box's extent overflows f32, so the shape cannot
    /// be normalised; the value is the largest |coordinate|, formatted.
    #[error(
        "mesh coordinates are too large (up to {0}): the bounding box overflows f32, so the \
         shape cannot be normalised; rescale the mesh"
    )]
    TooLarge(String),
    /// All faces have zero area, so no surface can be sampled.
    #[error("mesh is degenerate (zero surface area)")]
    Degenerate,
    /// A face refers to a vertex that does not exist.
    #[error("face index {0} is out of range")]
    BadIndex(u32),
}

impl DataError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        DataError::Io {
            path: path.into(),
            cause: source,
        }
    }
    /// A JSON error on `path`.
    pub fn json(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        DataError::Json {
            path: path.into(),
            message: message.to_string(),
        }
    }
    /// A mesh problem on `path`.
    pub fn mesh(path: impl Into<PathBuf>, problem: MeshProblem) -> Self {
        DataError::Mesh {
            path: path.into(),
            problem,
        }
    }
    /// A prepared-file problem on `path`.
    pub fn prepared(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        DataError::Prepared {
            path: path.into(),
            message: message.to_string(),
        }
    }
}
