//! Errors of the spectral stage.

/// What can go wrong computing a spectrum.
#[derive(Debug, thiserror::Error)]
pub enum SpectralError {
    /// The matrix is not what the solver needs (size, non-finite entries).
    #[error("distance matrix: {0}")]
    Shape(String),
    /// More eigenpairs asked for than the matrix has, or none.
    #[error("{0}")]
    Request(String),
    /// The Krylov–Schur iteration stopped before all requested pairs converged.
    #[error("the eigensolver converged {converged} of {wanted} eigenpairs")]
    NotConverged {
        /// Pairs converged.
        converged: usize,
        /// Pairs asked for.
        wanted: usize,
    },
    /// A file is unreadable or malformed.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Writing the result failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// Result with [`SpectralError`].
pub type Result<T> = std::result::Result<T, SpectralError>;
