//! The benchmark's errors: the pipeline's, files, and bad lists or settings.

use std::path::PathBuf;

/// What can go wrong in a benchmark.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The pipeline failed (a mesh, its distances, an analysis).
    #[error(transparent)]
    Pipeline(#[from] isoscope::Error),
    /// A mesh or ground-truth file could not be read, or an output not written.
    #[error(transparent)]
    Mesh(#[from] isoscope_mesh::MeshError),
    /// A file could not be read or written.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What failed, with the system's reason.
        message: String,
    },
    /// A bad pair list, missing input or contradictory setting (the user's to fix).
    #[error("{0}")]
    Usage(String),
    /// A plot could not be drawn (the plotting library's message).
    #[error("plot: {0}")]
    Plot(String),
    /// A PNG could not be written.
    #[error(transparent)]
    Image(#[from] isoscope_render::RenderError),
    /// An error with what was being done when it happened.
    #[error("{what}: {source}")]
    Context {
        /// The unit of work (a pair, a shape).
        what: String,
        /// The error.
        source: Box<Error>,
    },
}

impl Error {
    /// A file error with the I/O reason.
    pub fn file(path: impl Into<PathBuf>, what: &str, e: std::io::Error) -> Self {
        Error::File {
            path: path.into(),
            message: format!("{what} ({e})"),
        }
    }

    /// `self` with what was being done.
    pub fn context(self, what: impl Into<String>) -> Self {
        Error::Context {
            what: what.into(),
            source: Box::new(self),
        }
    }

    /// The error without its context (what was being done).
    pub fn root(&self) -> &Error {
        match self {
            Error::Context { source, .. } => source.root(),
            e => e,
        }
    }
}

/// A benchmark result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
