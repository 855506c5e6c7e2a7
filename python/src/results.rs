//! What the analyses return to Python: read-only objects whose array attributes are numpy arrays.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::arrays::{f64_out, ids_out};

/// An intrinsic self-symmetry map.
#[pyclass(frozen, get_all, module = "isoscope")]
pub struct Symmetry {
    /// partner[p]: the vertex symmetric to p, (n,) int64.
    pub partner: Py<PyArray1<i64>>,
    /// The paper's per-vertex symmetry measure, (n,) float64.
    pub measure: Py<PyArray1<f64>>,
    /// ε: the 95th percentile of `measure`.
    pub epsilon: f64,
    /// Geodesic distortion of the map on a sample (relative to the mean distance).
    pub distortion: f64,
    /// The sign of each eigenvector under the symmetry, (k0,) float64.
    pub signs: Py<PyArray1<f64>>,
}

impl Symmetry {
    /// The Python object of a symmetry map.
    pub fn new(py: Python<'_>, s: isoscope::SymmetryMap) -> Self {
        Symmetry {
            partner: ids_out(py, &s.map).unbind(),
            measure: f64_out(py, s.measure).unbind(),
            epsilon: s.epsilon,
            distortion: s.distortion,
            signs: f64_out(py, s.signs).unbind(),
        }
    }
}

#[pymethods]
impl Symmetry {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Symmetry({} vertices, epsilon {:.4}, distortion {:.4})",
            numpy::PyUntypedArrayMethods::len(self.partner.bind(py)),
            self.epsilon,
            self.distortion
        )
    }
}

/// A vertex map X → Y and its measures.
#[pyclass(frozen, get_all, module = "isoscope")]
pub struct Correspondence {
    /// map[p]: the vertex of Y matched to vertex p of X, (n_x,) int64.
    pub map: Py<PyArray1<i64>>,
    /// The paper's C_XY (higher: more alike).
    pub c_xy: f64,
    /// Geodesic distortion of the map on a sample (relative to the mean distance of X).
    pub distortion: f64,
    /// Per vertex of X, |Φ̄_X(p) − Φ̄_Y(π(p))|: low where the map is stable, (n_x,) float64.
    pub stability: Py<PyArray1<f64>>,
    /// The sign of each of Y's first eigenvectors relative to X's under the map.
    pub signs: Py<PyArray1<f64>>,
    /// Patches of X carried over by Y's symmetry (mirrored parts repaired).
    pub mirrored_patches: usize,
    /// Wall seconds of each step, in order.
    pub stages: Vec<(String, f64)>,
}

impl Correspondence {
    /// The Python object of a correspondence.
    pub fn new(py: Python<'_>, c: isoscope::Correspondence) -> Self {
        Correspondence {
            map: ids_out(py, &c.map).unbind(),
            c_xy: c.c_xy,
            distortion: c.distortion,
            stability: f64_out(py, c.stability).unbind(),
            signs: f64_out(py, c.signs).unbind(),
            mirrored_patches: c.mirrored_patches,
            stages: c.stages.merged(),
        }
    }
}

#[pymethods]
impl Correspondence {
    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "Correspondence({} vertices, C_XY {:.4}, distortion {:.4})",
            numpy::PyUntypedArrayMethods::len(self.map.bind(py)),
            self.c_xy,
            self.distortion
        )
    }
}

/// A map's geodesic errors (÷ √area Y) with left/right flips counted and, where the mirrored
/// truth is given, forgiven (then the better of the truth and its mirror image is used).
#[pyclass(frozen, get_all, module = "isoscope")]
pub struct Evaluation {
    /// Mean error, flips counted.
    pub mean_counted: f64,
    /// Share of points within 0.25, flips counted.
    pub within_counted: f64,
    /// Mean error, flips forgiven (None without `flip_y`).
    pub mean_forgiven: Option<f64>,
    /// Share within 0.25, flips forgiven (None without `flip_y`).
    pub within_forgiven: Option<f64>,
    /// Whether the map is closer to the mirrored truth (None without `flip_y`).
    pub flipped: Option<bool>,
    /// Per point, flips counted, (points,) float64.
    pub per_point: Py<PyArray1<f64>>,
    /// The cumulative curve, flips counted: (threshold, share within) for 0, 0.01, …, 0.25.
    pub curve: Py<PyArray2<f64>>,
}

impl Evaluation {
    /// The Python object of an evaluation.
    pub fn new(py: Python<'_>, e: isoscope::Evaluation) -> Self {
        let c = e.counted;
        let flat: Vec<f64> = c.curve.iter().flat_map(|&(t, s)| [t, s]).collect();
        let curve =
            numpy::ndarray::Array2::from_shape_vec((c.curve.len(), 2), flat).expect("pairs");
        Evaluation {
            mean_counted: c.mean,
            within_counted: c.within_quarter,
            mean_forgiven: e.forgiven.as_ref().map(|f| f.mean),
            within_forgiven: e.forgiven.as_ref().map(|f| f.within_quarter),
            flipped: e.forgiven.as_ref().map(|f| f.flipped),
            per_point: f64_out(py, c.per_point).unbind(),
            curve: PyArray2::from_owned_array(py, curve).unbind(),
        }
    }
}

#[pymethods]
impl Evaluation {
    fn __repr__(&self) -> String {
        format!(
            "Evaluation(mean {:.4} counted / {} forgiven, {:.1} % within 0.25)",
            self.mean_counted,
            self.mean_forgiven
                .map(|m| format!("{m:.4}"))
                .unwrap_or_else(|| "—".into()),
            100.0 * self.within_counted
        )
    }
}
