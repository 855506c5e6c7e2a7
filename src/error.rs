//! The facade's error: every stage's typed error, plus bad requests and cancellation.

/// What can go wrong in the pipeline, from loading a mesh to evaluating a map.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Reading, validating or writing a mesh.
    #[error(transparent)]
    Mesh(#[from] isoscope_mesh::MeshError),
    /// Computing, reading or writing distances.
    #[error(transparent)]
    Geodesic(#[from] isoscope_geodesic::GeodesicError),
    /// The eigensolver.
    #[error(transparent)]
    Spectral(#[from] isoscope_spectral::SpectralError),
    /// The GPU engine (`--backend gpu`; `auto` falls back to the CPU instead).
    #[error("GPU engine: {0}")]
    Gpu(#[from] isoscope_gpu::GpuError),
    /// An analysis refused its inputs.
    #[error(transparent)]
    Analysis(#[from] isoscope_analysis::AnalysisError),
    /// A request that cannot be served as asked (sizes that disagree, ids out of range…).
    #[error("{0}")]
    Invalid(String),
    /// The caller asked the work to stop.
    #[error("cancelled")]
    Cancelled,
}

impl From<isoscope_analysis::Cancelled> for Error {
    fn from(_: isoscope_analysis::Cancelled) -> Self {
        Error::Cancelled
    }
}

/// Result type of the facade.
pub type Result<T, E = Error> = std::result::Result<T, E>;
