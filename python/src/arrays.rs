//! numpy arrays in and out: inputs of any real (or integer) dtype are taken as contiguous
//! float64 / int64 / float32 through numpy itself (no copy when they already are), and results
//! become arrays that own the Rust buffers (no copy).

use numpy::ndarray::{Array1, Array2};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::invalid;

/// `np.ascontiguousarray(obj, dtype=dtype)`.
fn contiguous<'py>(obj: &Bound<'py, PyAny>, dtype: &str) -> PyResult<Bound<'py, PyAny>> {
    let np = obj.py().import("numpy")?;
    np.call_method1("ascontiguousarray", (obj, dtype))
}

/// The numpy dtype kind of `obj` ('f', 'i', 'u', 'b', …) after `np.asarray`.
fn kind(obj: &Bound<'_, PyAny>) -> PyResult<String> {
    let np = obj.py().import("numpy")?;
    np.call_method1("asarray", (obj,))?
        .getattr("dtype")?
        .getattr("kind")?
        .extract()
}

/// An (n, 3) array of coordinates (any real or integer dtype) as rows of f64.
pub fn points(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 3]>> {
    let k = kind(obj)?;
    if !matches!(k.as_str(), "f" | "i" | "u") {
        return Err(invalid(format!(
            "{what}: numbers expected, got dtype kind {k:?}"
        )));
    }
    let a = contiguous(obj, "float64")?;
    let a: PyReadonlyArray2<'_, f64> = a
        .extract()
        .map_err(|_| invalid(format!("{what}: a 2-dimensional (n, 3) array expected")))?;
    let shape = a.shape();
    if shape[1] != 3 {
        return Err(invalid(format!(
            "{what}: shape ({}, {}), expected (n, 3)",
            shape[0], shape[1]
        )));
    }
    let s = a.as_slice().map_err(|e| invalid(e.to_string()))?;
    Ok(s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// An (m, 3) array of vertex ids (any integer dtype) as rows of i64.
pub fn triangles(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[i64; 3]>> {
    let k = kind(obj)?;
    if !matches!(k.as_str(), "i" | "u") {
        return Err(invalid(format!(
            "{what}: integer vertex ids expected, got dtype kind {k:?}"
        )));
    }
    let a = contiguous(obj, "int64")?;
    let a: PyReadonlyArray2<'_, i64> = a
        .extract()
        .map_err(|_| invalid(format!("{what}: a 2-dimensional (m, 3) array expected")))?;
    let shape = a.shape();
    if shape[1] != 3 {
        return Err(invalid(format!(
            "{what}: shape ({}, {}), expected (m, 3) triangles",
            shape[0], shape[1]
        )));
    }
    let s = a.as_slice().map_err(|e| invalid(e.to_string()))?;
    Ok(s.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

/// A 1-d sequence of vertex ids below `n` (any integer dtype).
pub fn ids(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<u32>> {
    let k = kind(obj)?;
    if !matches!(k.as_str(), "i" | "u") {
        return Err(invalid(format!(
            "{what}: integer vertex ids expected, got dtype kind {k:?}"
        )));
    }
    let a = contiguous(obj, "int64")?;
    let a: numpy::PyReadonlyArray1<'_, i64> = a.extract().map_err(|_| {
        invalid(format!(
            "{what}: a 1-dimensional array of vertex ids expected"
        ))
    })?;
    let s = a.as_slice().map_err(|e| invalid(e.to_string()))?;
    s.iter()
        .enumerate()
        .map(|(i, &v)| {
            if v < 0 || v as u64 >= n as u64 {
                Err(invalid(format!(
                    "{what}: entry {i} is {v}, out of range (0..{n})"
                )))
            } else {
                Ok(v as u32)
            }
        })
        .collect()
}

/// A square float matrix of order `n` read in place as float32 (converted once, with a copy,
/// when it is not C-contiguous float32 already).
pub struct Matrix {
    array: Py<PyArray2<f32>>,
    ptr: *const f32,
    n: usize,
}

// SAFETY: the pointer is into the buffer of `array`, which this struct keeps alive; the buffer is
// only read, and the binding documents that an array handed in must not be changed during the call.
unsafe impl Send for Matrix {}
unsafe impl Sync for Matrix {}

impl std::fmt::Debug for Matrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "numpy float32 matrix {}×{}", self.n, self.n)
    }
}

impl Matrix {
    /// `obj` as an n×n float32 matrix; `what` names it in errors.
    pub fn new(obj: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Matrix> {
        let k = kind(obj)?;
        if !matches!(k.as_str(), "f" | "i" | "u") {
            return Err(invalid(format!(
                "{what}: numbers expected, got dtype kind {k:?}"
            )));
        }
        let a = contiguous(obj, "float32")?;
        let a: Bound<'_, PyArray2<f32>> = a
            .cast_into()
            .map_err(|_| invalid(format!("{what}: a 2-dimensional (n, n) matrix expected")))?;
        let shape = a.shape();
        if shape != [n, n] {
            return Err(invalid(format!(
                "{what}: a {}×{} matrix for a mesh of {n} vertices",
                shape[0], shape[1]
            )));
        }
        let ptr = a.data() as *const f32;
        Ok(Matrix {
            array: a.unbind(),
            ptr,
            n,
        })
    }

    /// The array, for the caller.
    #[allow(dead_code)]
    pub fn array(&self) -> &Py<PyArray2<f32>> {
        &self.array
    }
}

impl isoscope::MatrixStorage for Matrix {
    fn as_slice(&self) -> &[f32] {
        // SAFETY: `ptr` points at n² contiguous f32 kept alive by `array` (see above).
        unsafe { std::slice::from_raw_parts(self.ptr, self.n * self.n) }
    }

    fn dims(&self) -> (usize, usize) {
        (self.n, self.n)
    }
}

/// A row-major rows×cols buffer as a (rows, cols) array that owns it.
pub fn matrix_f32(
    py: Python<'_>,
    rows: usize,
    cols: usize,
    data: Vec<f32>,
) -> Bound<'_, PyArray2<f32>> {
    let a = Array2::from_shape_vec((rows, cols), data).expect("rows × cols entries");
    PyArray2::from_owned_array(py, a)
}

/// Ids as an int64 array.
pub fn ids_out<'py>(py: Python<'py>, ids: &[u32]) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_owned_array(py, Array1::from_iter(ids.iter().map(|&v| v as i64)))
}

/// Values as a float64 array that owns them.
pub fn f64_out(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// Marks an array read-only (it shares memory that others read).
pub fn read_only(a: &Bound<'_, PyAny>) -> PyResult<()> {
    let kwargs = PyDict::new(a.py());
    kwargs.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kwargs))?;
    Ok(())
}
