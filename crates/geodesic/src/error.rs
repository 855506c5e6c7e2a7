//! Typed errors of the geodesic crate.

use std::path::PathBuf;

/// What can go wrong computing, storing or reading distances.
#[derive(Debug, thiserror::Error)]
pub enum GeodesicError {
    /// The matrix would not fit in the memory available now.
    #[error(
        "a {rows}×{cols} f32 distance matrix needs {need_mib} MiB but only {available_mib} MiB are free ({limit}); \
         stream it to disk instead (--stream) or use fewer sources"
    )]
    TooLarge {
        /// Rows requested.
        rows: usize,
        /// Columns requested.
        cols: usize,
        /// Bytes needed, in MiB.
        need_mib: u64,
        /// Bytes available, in MiB.
        available_mib: u64,
        /// What limits them ([`crate::memory_room`]).
        limit: &'static str,
    },
    /// A whole job (several matrices and their analyses) would not fit, checked before it starts.
    #[error(
        "{job} needs {need_mib} MiB ({parts}) but only {available_mib} MiB are free ({limit}); {advice}"
    )]
    JobTooLarge {
        /// The job.
        job: String,
        /// Its parts and their sizes.
        parts: String,
        /// Bytes needed, in MiB.
        need_mib: u64,
        /// Bytes available, in MiB.
        available_mib: u64,
        /// What limits them ([`crate::memory_room`]).
        limit: &'static str,
        /// What would fit.
        advice: String,
    },
    /// The allocator refused memory that the check had allowed.
    #[error(
        "could not allocate a {rows}×{cols} f32 distance matrix ({need_mib} MiB): out of memory"
    )]
    AllocationFailed {
        /// Rows requested.
        rows: usize,
        /// Columns requested.
        cols: usize,
        /// Bytes asked for, in MiB.
        need_mib: u64,
    },
    /// A file could not be read or written.
    #[error("{}: {message}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What was being done.
        message: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A `.npy` file is malformed or holds something other than what is asked for.
    #[error("{}: {message}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A bad request (source id out of range, empty source list…).
    #[error("{0}")]
    Invalid(String),
}

/// Result type of the geodesic crate.
pub type Result<T, E = GeodesicError> = std::result::Result<T, E>;
