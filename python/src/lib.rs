//! The `isoscope._isoscope` extension: meshes, geodesic distance matrices, spectra, symmetry
//! maps, correspondences and their evaluation, through the same pipeline as the CLI
//! ([`isoscope`]), with numpy arrays in and out.

mod arrays;
mod benchmark;
mod control;
mod errors;
mod results;

use std::path::PathBuf;
use std::sync::Arc;

use isoscope::mesh::RepairOptions;
use isoscope::{
    Backend, CorrespondenceOptions, DistanceOptions, Distances, Shape, Sources, SymmetryOptions,
    Truth,
};
use numpy::ndarray::ArrayView2;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use crate::arrays::Matrix;
use crate::errors::{invalid, to_py};
use crate::results::{Correspondence, Evaluation, Symmetry};

/// A triangle mesh, validated and repaired as a file would be, with its distances and spectrum
/// cached once computed.
#[pyclass(frozen, module = "isoscope")]
pub struct Mesh {
    shape: Arc<Shape>,
}

#[pymethods]
impl Mesh {
    /// A mesh from vertex positions (n, 3) and triangles (m, 3) of 0-based vertex ids, any real /
    /// integer dtypes.
    #[new]
    #[pyo3(signature = (vertices, faces, name = None, fix_orientation = false, largest_component = false))]
    fn new(
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        name: Option<String>,
        fix_orientation: bool,
        largest_component: bool,
    ) -> PyResult<Self> {
        let positions = arrays::points(vertices, "vertices")?;
        let triangles = arrays::triangles(faces, "faces")?;
        let repair = repair_options(fix_orientation, largest_component);
        let name = name.unwrap_or_else(|| "<arrays>".to_string());
        let shape = Shape::from_arrays(name, positions, &triangles, &repair).map_err(to_py)?;
        Ok(Mesh {
            shape: Arc::new(shape),
        })
    }

    /// Vertex positions, (n, 3) float64 (a copy).
    #[getter]
    fn vertices<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let p = &self.shape.mesh.positions;
        let flat: Vec<f64> = p.iter().flatten().copied().collect();
        let a = numpy::ndarray::Array2::from_shape_vec((p.len(), 3), flat).expect("n × 3");
        PyArray2::from_owned_array(py, a)
    }

    /// Triangles, (m, 3) int64 (a copy).
    #[getter]
    fn faces<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let t = &self.shape.mesh.triangles;
        let flat: Vec<i64> = t.iter().flatten().map(|&v| v as i64).collect();
        let a = numpy::ndarray::Array2::from_shape_vec((t.len(), 3), flat).expect("m × 3");
        PyArray2::from_owned_array(py, a)
    }

    /// Total surface area.
    #[getter]
    fn area(&self) -> f64 {
        self.shape.area()
    }

    /// The name used in messages (the file path for a loaded mesh).
    #[getter]
    fn name(&self) -> String {
        self.shape.name.clone()
    }

    /// Number of vertices.
    fn __len__(&self) -> usize {
        self.shape.vertex_count()
    }

    fn __repr__(&self) -> String {
        format!(
            "Mesh({:?}, {} vertices, {} faces, area {:.6})",
            self.shape.name,
            self.shape.vertex_count(),
            self.shape.mesh.triangles.len(),
            self.shape.area()
        )
    }
}

fn repair_options(fix_orientation: bool, largest_component: bool) -> RepairOptions {
    RepairOptions {
        fix_orientation,
        largest_component,
        ..Default::default()
    }
}

/// Reads a mesh file (.off, .obj, .ply, .gltf, .glb) or a built-in shape (`builtin:NAME`).
#[pyfunction]
#[pyo3(signature = (path, fix_orientation = false, largest_component = false))]
fn load(
    py: Python<'_>,
    path: PathBuf,
    fix_orientation: bool,
    largest_component: bool,
) -> PyResult<Mesh> {
    let repair = repair_options(fix_orientation, largest_component);
    let shape = py.detach(|| Shape::load(&path, &repair)).map_err(to_py)?;
    Ok(Mesh {
        shape: Arc::new(shape),
    })
}

/// The rows asked for: None (all), an int K (farthest points), or vertex ids.
fn parse_sources(sources: Option<&Bound<'_, PyAny>>, n: usize) -> PyResult<Sources> {
    let Some(s) = sources else {
        return Ok(Sources::All);
    };
    if let Ok(k) = s.extract::<i64>() {
        if k <= 0 {
            return Err(invalid(format!("sources={k}: ask for at least one")));
        }
        return Ok(Sources::Farthest(k as usize));
    }
    Ok(Sources::Ids(arrays::ids(s, n, "sources")?))
}

/// The mesh's cached all-pairs matrix as a read-only array over its memory (no copy).
fn cached_view<'py>(mesh: &Bound<'py, Mesh>) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let shape = &mesh.get().shape;
    let d = shape
        .distances_if_known()
        .ok_or_else(|| invalid("distances not computed"))?;
    let n = shape.vertex_count();
    let view = ArrayView2::from_shape((n, n), d.as_slice()).expect("n × n");
    // SAFETY: the memory belongs to the Shape inside `mesh`, which the array keeps alive as its
    // base object; the matrix is never changed once set, and the array is made read-only.
    let a = unsafe { PyArray2::borrow_from_array(&view, mesh.clone().into_any()) };
    arrays::read_only(a.as_any())?;
    Ok(a)
}

/// Geodesic distances of a mesh as float32 (rows, n).
#[pyfunction]
#[pyo3(signature = (mesh, sources = None, backend = "auto", threads = None, progress = None))]
fn distances<'py>(
    py: Python<'py>,
    mesh: &Bound<'py, Mesh>,
    sources: Option<&Bound<'py, PyAny>>,
    backend: &str,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = mesh.get().shape.clone();
    let sources = parse_sources(sources, shape.vertex_count())?;
    let backend: Backend = backend.parse().map_err(to_py)?;
    let options = DistanceOptions {
        backend,
        ..Default::default()
    };
    // All pairs on the CPU's fast marching are the pipeline's own matrix: computed once, kept
    // with the mesh, handed out without a copy.
    let all_on_fmm = sources == Sources::All && backend == Backend::Fmm;
    let all_on_auto = sources == Sources::All && backend == Backend::Auto;
    let rows = control::run(py, threads, progress.as_ref(), |c| {
        if all_on_fmm || (all_on_auto && !isoscope::hardware_gpu_present()) {
            return shape.distances(c).map(|_| None);
        }
        isoscope::distance_rows(&shape.mesh, &shape.topology, &sources, &options, c).map(Some)
    })?
    .map_err(to_py)?;
    Ok(match rows {
        None => cached_view(mesh)?.into_any(),
        Some((_, d)) => {
            let (r, n) = (d.rows(), d.cols());
            arrays::matrix_f32(py, r, n, d.into_vec()).into_any()
        }
    })
}

/// (values, vectors): the top-k eigenpairs of the raw D_g by |λ|, values (k,) and vectors (n, k)
/// float64, from a mesh (its all-pairs matrix, or Nyström from `landmarks` farthest-point rows)
/// or from a square matrix.
#[pyfunction]
#[pyo3(signature = (x, k = 20, landmarks = None, threads = None, progress = None))]
fn spectrum<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
    k: usize,
    landmarks: Option<usize>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyAny>)> {
    let s = if let Ok(mesh) = x.cast::<Mesh>() {
        let shape = mesh.get().shape.clone();
        control::run(py, threads, progress.as_ref(), |c| match landmarks {
            None => shape.spectrum(k, c),
            Some(m) => nystrom_spectrum(&shape, m, k, c).map(Arc::new),
        })?
        .map_err(to_py)?
    } else {
        if landmarks.is_some() {
            return Err(invalid(
                "landmarks: only with a mesh (a matrix has all its rows)",
            ));
        }
        let shape = x
            .getattr("shape")?
            .extract::<Vec<usize>>()
            .map_err(|_| invalid("spectrum: a Mesh or a square (n, n) distance matrix expected"))?;
        let n = shape.first().copied().unwrap_or(0);
        let m = Matrix::new(x, n, "the distance matrix")?;
        control::run(py, threads, progress.as_ref(), |_| {
            isoscope::spectrum_of(isoscope::MatrixStorage::as_slice(&m), n, k, "the matrix")
                .map(Arc::new)
        })?
        .map_err(to_py)?
    };
    let n = s.n;
    let vectors = numpy::ndarray::Array2::from_shape_vec((s.values.len(), n), s.vectors.clone())
        .expect("k × n");
    let vectors = PyArray2::from_owned_array(py, vectors).call_method0("transpose")?;
    Ok((arrays::f64_out(py, s.values.clone()), vectors))
}

/// Nyström eigenpairs from `m` landmark rows (geodesic farthest points, fast marching).
fn nystrom_spectrum(
    shape: &Shape,
    m: usize,
    k: usize,
    c: &dyn isoscope::Control,
) -> isoscope::Result<isoscope::spectral::Spectrum> {
    let (ids, rows) = isoscope::distance_rows(
        &shape.mesh,
        &shape.topology,
        &Sources::Farthest(m),
        &DistanceOptions::default(),
        c,
    )?;
    c.stage("Nyström eigenpairs");
    Ok(isoscope::spectral::nystrom(
        rows.as_slice(),
        &ids,
        shape.vertex_count(),
        isoscope::spectral::Kernel::Raw,
        k,
    )?)
}

/// The shape an analysis runs on: the mesh's own (cached distances), or, with a matrix given, a
/// copy of the mesh reading that matrix in place.
fn analysed(mesh: &Mesh, d: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Arc<Shape>> {
    let Some(d) = d else {
        return Ok(mesh.shape.clone());
    };
    let s = &mesh.shape;
    let m = Matrix::new(d, s.vertex_count(), what)?;
    let shape = Shape::from_parts(s.name.clone(), s.mesh.clone(), s.topology.clone());
    shape
        .set_distances(Distances::External(Box::new(m)))
        .map_err(to_py)?;
    Ok(Arc::new(shape))
}

/// A ValueError where a matrix is given for a mesh the analysis takes on a decimation (it would
/// not be read), naming the option that would read it.
fn unread_matrix(
    mesh: &Mesh,
    d: Option<&Bound<'_, PyAny>>,
    what: &str,
    multires: &isoscope::MultiresolutionOptions,
) -> PyResult<()> {
    let n = mesh.shape.vertex_count();
    if d.is_some() && multires.decimates(n) {
        return Err(invalid(format!(
            "{what}: the mesh has {n} vertices, above options[\"multiresolution\"][\"above\"] = \
             {}, so it is analysed on a decimation and the matrix would not be read; pass \
             options={{\"multiresolution\": {{\"above\": 0}}}} to use it",
            multires.above
        )));
    }
    Ok(())
}

/// Options of an analysis from a dict with any subset of its fields (as `--config` takes them):
/// the library's defaults where None; unknown fields are a ValueError.
fn options_from<T: serde::de::DeserializeOwned + Default>(
    options: Option<&Bound<'_, PyAny>>,
) -> PyResult<T> {
    let Some(o) = options else {
        return Ok(T::default());
    };
    let json: String = o
        .py()
        .import("json")?
        .call_method1("dumps", (o,))?
        .extract()?;
    serde_json::from_str(&json).map_err(|e| invalid(format!("options: {e}")))
}

/// The default options of `symmetry` and `correspond` as dicts.
#[pyfunction]
fn default_options(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let text = serde_json::json!({
        "symmetry": SymmetryOptions::default(),
        "correspond": CorrespondenceOptions::default(),
    })
    .to_string();
    py.import("json")?.call_method1("loads", (text,))
}

/// The intrinsic self-symmetry map of a mesh.
#[pyfunction]
#[pyo3(signature = (mesh, distances = None, k = 20, options = None, threads = None, progress = None))]
fn symmetry(
    py: Python<'_>,
    mesh: &Bound<'_, Mesh>,
    distances: Option<&Bound<'_, PyAny>>,
    k: usize,
    options: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Symmetry> {
    let options: SymmetryOptions = options_from(options)?;
    unread_matrix(mesh.get(), distances, "distances", &options.multiresolution)?;
    let shape = analysed(mesh.get(), distances, "distances")?;
    let s = control::run(py, threads, progress.as_ref(), |c| {
        isoscope::symmetry(&shape, k, options, c)
    })?
    .map_err(to_py)?;
    Ok(Symmetry::new(py, s))
}

/// The correspondence X → Y, with no prior map.
#[pyfunction]
#[pyo3(signature = (mesh_x, mesh_y, distances_x = None, distances_y = None, k = 20, options = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn correspond(
    py: Python<'_>,
    mesh_x: &Bound<'_, Mesh>,
    mesh_y: &Bound<'_, Mesh>,
    distances_x: Option<&Bound<'_, PyAny>>,
    distances_y: Option<&Bound<'_, PyAny>>,
    k: usize,
    options: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Correspondence> {
    let options: CorrespondenceOptions = options_from(options)?;
    unread_matrix(
        mesh_x.get(),
        distances_x,
        "distances_x",
        &options.multiresolution,
    )?;
    unread_matrix(
        mesh_y.get(),
        distances_y,
        "distances_y",
        &options.multiresolution,
    )?;
    let x = analysed(mesh_x.get(), distances_x, "distances_x")?;
    let y = analysed(mesh_y.get(), distances_y, "distances_y")?;
    let c = control::run(py, threads, progress.as_ref(), |c| {
        isoscope::correspond(&x, &y, k, options, c)
    })?
    .map_err(to_py)?;
    Ok(Correspondence::new(py, c))
}

/// The geodesic error of a map X → Y against ground truth (÷ √area Y).
#[pyfunction]
#[pyo3(signature = (mesh_y, map, truth_x, truth_y, flip_y = None, distances_y = None, threads = None, progress = None))]
#[allow(clippy::too_many_arguments)]
fn evaluate(
    py: Python<'_>,
    mesh_y: &Bound<'_, Mesh>,
    map: &Bound<'_, PyAny>,
    truth_x: &Bound<'_, PyAny>,
    truth_y: &Bound<'_, PyAny>,
    flip_y: Option<&Bound<'_, PyAny>>,
    distances_y: Option<&Bound<'_, PyAny>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Evaluation> {
    let y = analysed(mesh_y.get(), distances_y, "distances_y")?;
    let ny = y.vertex_count();
    let map = arrays::ids(map, ny, "map")?;
    let truth = Truth {
        points: arrays::ids(truth_x, map.len(), "truth_x")?,
        targets: arrays::ids(truth_y, ny, "truth_y")?,
        flipped: flip_y.map(|f| arrays::ids(f, ny, "flip_y")).transpose()?,
    };
    let e = control::run(py, threads, progress.as_ref(), |c| {
        isoscope::evaluate(&y, &map, &truth, c)
    })?
    .map_err(to_py)?;
    Ok(Evaluation::new(py, e))
}

/// The extension module.
#[pymodule]
fn _isoscope(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Mesh>()?;
    m.add_class::<Symmetry>()?;
    m.add_class::<Correspondence>()?;
    m.add_class::<Evaluation>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(distances, m)?)?;
    m.add_function(wrap_pyfunction!(spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(symmetry, m)?)?;
    m.add_function(wrap_pyfunction!(correspond, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(default_options, m)?)?;
    m.add_class::<benchmark::BenchmarkRun>()?;
    m.add_function(wrap_pyfunction!(benchmark::benchmark_shape, m)?)?;
    m.add_function(wrap_pyfunction!(benchmark::benchmark_pair, m)?)?;
    m.add_function(wrap_pyfunction!(benchmark::benchmark_symmetry, m)?)?;
    m.add_function(wrap_pyfunction!(benchmark::cache_mesh, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
