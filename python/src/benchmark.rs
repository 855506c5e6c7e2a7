//! The benchmark's units of work for `isoscope.cluster`: a run's plan and record on the driver
//! ([`BenchmarkRun`]), and the units a worker runs from the run's job (a JSON string) and names —
//! the same functions `isoscope benchmark` runs, so the rows are the same.

use std::path::PathBuf;
use std::sync::Mutex;

use isoscope_benchmark::run::{pair_name, symmetry_name};
use isoscope_benchmark::{
    Error, GroundTruth, Job, Options, Plan, Recorder, Row, Settings, Timings,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::control;
use crate::errors::py_error;

/// The exception for a benchmark error (the pipeline's as [`to_py`] maps them).
fn bench_to_py(e: Error) -> PyErr {
    let message = e.to_string();
    match e.root() {
        Error::Pipeline(p) => py_error(p, message),
        Error::Mesh(isoscope::mesh::MeshError::Io { .. }) | Error::File { .. } => {
            PyOSError::new_err(message)
        }
        Error::Mesh(_) | Error::Usage(_) => PyValueError::new_err(message),
        _ => PyRuntimeError::new_err(message),
    }
}

/// A benchmark run on the driver: its plan (inputs checked, an earlier run's rows kept, the work
/// left) and the record the finished units' rows are appended to.
#[pyclass(frozen, module = "isoscope")]
pub struct BenchmarkRun {
    plan: Plan,
    recorder: Mutex<Option<Recorder>>,
}

impl BenchmarkRun {
    fn with_recorder<T>(&self, f: impl FnOnce(&mut Recorder) -> PyResult<T>) -> PyResult<T> {
        let mut held = self.recorder.lock().unwrap_or_else(|p| p.into_inner());
        let r = held
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err("this benchmark run is finished"))?;
        f(r)
    }
}

fn row(line: &str) -> PyResult<Row> {
    Row::from_csv(line)
        .ok_or_else(|| PyValueError::new_err(format!("not a benchmark row: {line:?}")))
}

#[pymethods]
impl BenchmarkRun {
    /// Plans a run as `isoscope benchmark` does (same arguments, `options` as JSON text).
    #[new]
    #[pyo3(signature = (pairs, output, data = None, cache = None, gt = "vts", half = "all", symmetry = false, k = 20, options = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        pairs: PathBuf,
        output: PathBuf,
        data: Option<PathBuf>,
        cache: Option<PathBuf>,
        gt: &str,
        half: &str,
        symmetry: bool,
        k: usize,
        options: Option<&str>,
    ) -> PyResult<Self> {
        let options = match options {
            Some(text) => Options::from_json(text).map_err(bench_to_py)?,
            None => Options::default(),
        };
        let settings = Settings {
            pairs,
            data,
            output,
            cache,
            gt: GroundTruth::parse(gt).map_err(bench_to_py)?,
            symmetry,
            k,
            half: half.to_string(),
            options,
        };
        let (plan, recorder) = py
            .detach(|| {
                let plan = Plan::new(settings)?;
                let recorder = plan.recorder()?;
                Ok::<_, Error>((plan, recorder))
            })
            .map_err(bench_to_py)?;
        Ok(BenchmarkRun {
            plan,
            recorder: Mutex::new(Some(recorder)),
        })
    }

    /// What every unit shares, as JSON: the argument of the unit functions.
    #[getter]
    fn job(&self) -> String {
        self.plan.job().to_json()
    }

    /// The pairs of the list (of the half asked for), in order.
    #[getter]
    fn pairs(&self) -> Vec<(String, String)> {
        self.plan.list.clone()
    }

    /// The pairs still to compute.
    #[getter]
    fn pairs_todo(&self) -> Vec<(String, String)> {
        self.plan.todo.clone()
    }

    /// The shapes whose symmetry map is still to compute.
    #[getter]
    fn symmetry_todo(&self) -> Vec<String> {
        self.plan.symmetry_todo.clone()
    }

    /// The shapes the work left reads: a `benchmark_shape` unit each, before their pairs.
    #[getter]
    fn shapes(&self) -> Vec<String> {
        self.plan.shapes.clone()
    }

    /// The output folder.
    #[getter]
    fn output(&self) -> PathBuf {
        self.plan.settings.output.clone()
    }

    /// Records a pair's row (a line `benchmark_pair` returned), appended to pairs.csv at once.
    fn record_pair(&self, line: &str) -> PyResult<()> {
        let r = row(line)?;
        self.with_recorder(|rec| rec.pair(r).map_err(bench_to_py))
    }

    /// Records a symmetry map's row, appended to symmetry.csv at once.
    fn record_symmetry(&self, line: &str) -> PyResult<()> {
        let r = row(line)?;
        self.with_recorder(|rec| rec.symmetry(r).map_err(bench_to_py))
    }

    /// Records that the pair `a` → `b` failed with `error` (the run goes on).
    fn record_pair_failure(&self, a: &str, b: &str, error: &str) -> PyResult<()> {
        self.with_recorder(|rec| {
            rec.failure(pair_name(a, b), error);
            Ok(())
        })
    }

    /// Records that the symmetry map of `a` failed with `error`.
    fn record_symmetry_failure(&self, a: &str, error: &str) -> PyResult<()> {
        self.with_recorder(|rec| {
            rec.failure(symmetry_name(a), error);
            Ok(())
        })
    }

    /// Writes summary.json, the plots and (with `report`) the HTML report; returns the summary
    /// as JSON text. `jobs`: units run at once; the seconds spent on distances, spectra and maps.
    #[pyo3(signature = (report = None, jobs = 1, distances = 0.0, spectra = 0.0, maps = 0.0))]
    fn finish(
        &self,
        py: Python<'_>,
        report: Option<PathBuf>,
        jobs: usize,
        distances: f64,
        spectra: f64,
        maps: f64,
    ) -> PyResult<String> {
        let rec = self
            .recorder
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
            .ok_or_else(|| PyRuntimeError::new_err("this benchmark run is finished"))?;
        let timings = Timings {
            distances,
            spectra,
            maps,
        };
        py.detach(|| rec.finish(&self.plan, timings, report.as_deref(), jobs))
            .map(|s| s.to_json())
            .map_err(bench_to_py)
    }
}

/// A shape's unit: its D_g and spectrum into the job's cache (nothing when cached, or when the
/// run takes it on decimations). Returns {"distances": s or None, "spectrum": s or None}: the
/// seconds spent computing each now.
#[pyfunction]
#[pyo3(signature = (job, name, threads = None))]
pub fn benchmark_shape<'py>(
    py: Python<'py>,
    job: &str,
    name: &str,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let job = Job::from_json(job).map_err(bench_to_py)?;
    let times = control::run(py, threads, None, |_| job.shape(name).map(|(_, t)| t))?
        .map_err(|e| bench_to_py(e.context(format!("shape {name}"))))?;
    let d = PyDict::new(py);
    d.set_item("distances", times.distances)?;
    d.set_item("spectrum", times.spectrum)?;
    Ok(d)
}

/// A pair's unit: the correspondence `a` → `b` evaluated; returns its row as a CSV line.
#[pyfunction]
#[pyo3(signature = (job, a, b, threads = None))]
pub fn benchmark_pair(
    py: Python<'_>,
    job: &str,
    a: &str,
    b: &str,
    threads: Option<usize>,
) -> PyResult<String> {
    let job = Job::from_json(job).map_err(bench_to_py)?;
    control::run(py, threads, None, |_| job.pair(a, b))?
        .map(|r| r.to_csv())
        .map_err(bench_to_py)
}

/// A symmetry unit: the symmetry map of `a` evaluated; returns its row as a CSV line.
#[pyfunction]
#[pyo3(signature = (job, a, threads = None))]
pub fn benchmark_symmetry(
    py: Python<'_>,
    job: &str,
    a: &str,
    threads: Option<usize>,
) -> PyResult<String> {
    let job = Job::from_json(job).map_err(bench_to_py)?;
    control::run(py, threads, None, |_| job.symmetry(a))?
        .map(|r| r.to_csv())
        .map_err(bench_to_py)
}

/// A mesh file's D_g (`.npy`) and top-`k` spectrum (`.npz`) into the cache folder, keyed by
/// its content and the code's version (read back when there). Returns {"distances": path,
/// "spectrum": path, "vertices": n, "seconds_distances": s or None, "seconds_spectrum": s or
/// None} (None: it was cached).
#[pyfunction]
#[pyo3(signature = (path, cache, k = 20, threads = None))]
pub fn cache_mesh<'py>(
    py: Python<'py>,
    path: PathBuf,
    cache: PathBuf,
    k: usize,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use isoscope::cache::{
        cached_distances, cached_spectrum, file_key, matrix_path, spectrum_path,
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let work = |_: &control::PyControl| -> isoscope::Result<_> {
        let shape = isoscope::Shape::load(&path, &Default::default())?;
        let content = file_key(&path)?;
        let n = shape.vertex_count();
        let k = k.min(n);
        let unattended = isoscope::Unattended;
        let d = cached_distances(&shape, &cache, &stem, content, &unattended)?;
        let s = cached_spectrum(&shape, &cache, &stem, content, k, &unattended)?;
        Ok((
            matrix_path(&cache, &stem, content),
            spectrum_path(&cache, &stem, content, k),
            n,
            d,
            s,
        ))
    };
    let (dp, sp, n, d, s) = control::run(py, threads, None, work)?.map_err(crate::errors::to_py)?;
    let out = PyDict::new(py);
    out.set_item("distances", dp)?;
    out.set_item("spectrum", sp)?;
    out.set_item("vertices", n)?;
    out.set_item("seconds_distances", d)?;
    out.set_item("seconds_spectrum", s)?;
    Ok(out)
}
