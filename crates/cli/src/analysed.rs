//! Loading a shape for the analyses: the mesh, its geodesic distance matrix (computed with the
//! CPU FIM and symmetrised, with a progress bar, or read from a cached `D.npy`) and its spectrum.

use std::path::Path;

use anyhow::{Context as _, Result};
use isoscope_geodesic::{DistanceMatrix, FimOptions, FimSolver};
use isoscope_mesh::{LoadedMesh, RepairOptions, Topology, TriMesh};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, top_k};

use crate::commands::UsageError;
use crate::input;

/// One side of a correspondence: the analysed mesh with its distances, spectrum and surface.
pub fn shape_of(a: &Analysed) -> isoscope_analysis::Shape<'_> {
    isoscope_analysis::Shape {
        distances: a.distances.as_slice(),
        spectrum: &a.spectrum,
        area: a.mesh.mesh.total_area(),
        surface: Some(&a.mesh.mesh),
        symmetry: None,
    }
}

/// A mesh with its distances and spectrum.
pub struct Analysed {
    /// The mesh as loaded.
    pub mesh: LoadedMesh,
    /// Its symmetric all-pairs geodesic distance matrix.
    pub distances: DistanceMatrix,
    /// Top-k eigenpairs of the raw D_g.
    pub spectrum: Spectrum,
    /// Seconds spent loading the mesh, on its distance matrix (computed or read) and on its
    /// spectrum.
    pub seconds: [f64; 3],
}

/// The distance matrix of `m`: read from `cached` (checked square and of m's size) or computed.
pub fn distance_matrix(
    m: &LoadedMesh,
    cached: Option<&Path>,
    quiet: bool,
) -> Result<DistanceMatrix> {
    let n = m.mesh.vertex_count();
    if let Some(path) = cached {
        let d = DistanceMatrix::read_npy(path)?;
        if d.rows() != n || d.cols() != n {
            return Err(UsageError(format!(
                "{}: a {}×{} matrix for a mesh of {n} vertices",
                path.display(),
                d.rows(),
                d.cols()
            ))
            .into());
        }
        return Ok(d);
    }
    compute_distance_matrix(&m.mesh, &m.topology, quiet)
}

/// The all-pairs matrix of a mesh by fast marching with symmetric reuse (the `fmm` backend of
/// `isoscope distances`), checked against memory first, with a progress bar unless `quiet`.
pub fn compute_distance_matrix(
    mesh: &TriMesh,
    topology: &Topology,
    quiet: bool,
) -> Result<DistanceMatrix> {
    let solver = FimSolver::new(mesh, topology, FimOptions::default());
    let pb = crate::progress::rows_bar(mesh.vertex_count() as u64, quiet);
    let (d, _) = solver.marching_all_pairs(&|k| pb.inc(k as u64))?;
    pb.finish_and_clear();
    Ok(d)
}

/// Loads `arg`, its distances and `k` eigenpairs.
pub fn analyse(
    arg: &Path,
    cached: Option<&Path>,
    k: usize,
    repair: &RepairOptions,
    quiet: bool,
) -> Result<Analysed> {
    let t = std::time::Instant::now();
    let mesh = input::load(arg, repair)?;
    let loaded = t.elapsed().as_secs_f64();
    let n = mesh.mesh.vertex_count();
    if k == 0 || k > n {
        return Err(UsageError(format!("-k {k}: between 1 and {n} for {}", arg.display())).into());
    }
    let t = std::time::Instant::now();
    let distances = distance_matrix(&mesh, cached, quiet)?;
    let measured = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let spectrum = spectrum_of(distances.as_slice(), n, k, &arg.display().to_string())?;
    let seconds = [loaded, measured, t.elapsed().as_secs_f64()];
    tracing::debug!(shape = %arg.display(), ?seconds, "load, distances, spectrum");
    Ok(Analysed {
        mesh,
        distances,
        spectrum,
        seconds,
    })
}

/// Top-`k` eigenpairs of the raw kernel of the n×n matrix `d` (read in place); `what` names
/// the shape in errors.
pub fn spectrum_of(d: &[f32], n: usize, k: usize, what: &str) -> Result<Spectrum> {
    let op =
        DistanceOperator::new(d, n, Kernel::Raw).map_err(|e| UsageError(format!("{what}: {e}")))?;
    top_k(&op, k, 1e-10).with_context(|| format!("eigensolver on {what}"))
}
