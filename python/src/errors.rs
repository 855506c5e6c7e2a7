//! The pipeline's errors as Python exceptions: bad input is `ValueError`, files `OSError`, a
//! matrix that does not fit `MemoryError`, the GPU `RuntimeError`; the message is the CLI's.

use isoscope::Error;
use isoscope::geodesic::GeodesicError;
use isoscope::mesh::MeshError;
use pyo3::PyErr;
use pyo3::exceptions::{
    PyKeyboardInterrupt, PyMemoryError, PyOSError, PyRuntimeError, PyValueError,
};

/// The exception for a pipeline error.
pub fn to_py(e: Error) -> PyErr {
    py_error(&e, e.to_string())
}

/// The exception of the kind `e` calls for, with `message` (`e`'s, or with more context).
pub fn py_error(e: &Error, message: String) -> PyErr {
    match e {
        Error::Mesh(MeshError::Io { .. }) | Error::Geodesic(GeodesicError::Io { .. }) => {
            PyOSError::new_err(message)
        }
        Error::Geodesic(
            GeodesicError::TooLarge { .. }
            | GeodesicError::JobTooLarge { .. }
            | GeodesicError::AllocationFailed { .. },
        ) => PyMemoryError::new_err(message),
        Error::Gpu(_) => PyRuntimeError::new_err(message),
        Error::Cancelled | Error::Analysis(isoscope::AnalysisError::Cancelled) => {
            PyKeyboardInterrupt::new_err(message)
        }
        _ => PyValueError::new_err(message),
    }
}

/// A `ValueError` with `message`.
pub fn invalid(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}
