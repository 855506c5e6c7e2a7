//! Distance matrices of a mesh as the pipeline computes them: all pairs by fast marching with
//! symmetric reuse (the default, exactly symmetric), or rows from chosen sources on any engine,
//! with progress and cancellation through a [`Control`].

use isoscope_analysis::Control;
use isoscope_geodesic::{
    DistanceMatrix, FimOptions, FimSolver, LANES, check_fits, geodesic_fps, matrix_bytes,
};
use isoscope_mesh::{Topology, TriMesh};

use crate::engine::{Backend, DistanceEngine, DistanceOptions};
use crate::error::{Error, Result};

/// Which rows of the distance matrix to compute.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sources {
    /// Every vertex: the n×n matrix.
    All,
    /// K sources by geodesic farthest-point sampling from vertex 0 (K×n).
    Farthest(usize),
    /// These vertices, in this order.
    Ids(Vec<u32>),
}

impl Sources {
    /// The source vertices of a mesh of `n` vertices (farthest points need the solver), checked.
    pub fn resolve(&self, solver: &FimSolver) -> Result<Vec<u32>> {
        let n = solver.vertex_count();
        match self {
            Sources::All => Ok((0..n as u32).collect()),
            Sources::Farthest(0) => Err(Error::Invalid("0 sources: ask for at least one".into())),
            Sources::Farthest(k) => Ok(geodesic_fps(solver, (*k).min(n), 0)),
            Sources::Ids(ids) => {
                if ids.is_empty() {
                    return Err(Error::Invalid("an empty list of sources".into()));
                }
                if let Some((i, &v)) = ids.iter().enumerate().find(|(_, v)| **v as usize >= n) {
                    return Err(Error::Invalid(format!(
                        "source {i} is vertex {v}: out of range (the mesh has {n} vertices)"
                    )));
                }
                Ok(ids.clone())
            }
        }
    }
}

/// The all-pairs matrix of a mesh as every front end computes it: fast marching with symmetric
/// reuse (exactly symmetric), refused up front when it does not fit, cancelled between blocks of
/// rows when `control` asks.
pub fn all_pairs(
    mesh: &TriMesh,
    topology: &Topology,
    control: &dyn Control,
) -> Result<DistanceMatrix> {
    let solver = FimSolver::new(mesh, topology, FimOptions::default());
    all_pairs_with(&solver, control)
}

/// [`all_pairs`] with the solver built already.
pub fn all_pairs_with(solver: &FimSolver, control: &dyn Control) -> Result<DistanceMatrix> {
    control.stage("geodesic distances (fast marching)");
    control.steps(solver.vertex_count() as u64);
    let tick = |k: usize| control.advance(k as u64);
    match solver.marching_all_pairs_until(&tick, &|| control.cancelled())? {
        Some((d, _)) => Ok(d),
        None => Err(Error::Cancelled),
    }
}

/// The rows of `sources` on the engine of `options`, as a matrix with the source ids of its
/// rows. All pairs on `fmm` use symmetric reuse; other requests are computed in blocks, with a
/// cancel check between them. The matrix is checked against memory before any work.
pub fn distance_rows(
    mesh: &TriMesh,
    topology: &Topology,
    sources: &Sources,
    options: &DistanceOptions,
    control: &dyn Control,
) -> Result<(Vec<u32>, DistanceMatrix)> {
    let solver = FimSolver::new(mesh, topology, FimOptions::default());
    let ids = sources.resolve(&solver)?;
    let n = solver.vertex_count();
    let threads = rayon::current_num_threads();
    check_fits(ids.len(), n, 64 * n as u64 * LANES as u64 * threads as u64)?;
    let identity = ids.len() == n && ids.iter().enumerate().all(|(i, &s)| s as usize == i);
    if identity && options.backend == Backend::Fmm {
        return Ok((ids, all_pairs_with(&solver, control)?));
    }
    let mut engine = DistanceEngine::open(options, mesh, topology, &solver)?;
    if identity && engine.symmetric_reuse().is_some() {
        return Ok((ids, all_pairs_with(&solver, control)?));
    }
    control.stage("geodesic distances");
    control.steps(ids.len() as u64);
    let mut d = DistanceMatrix::zeros(ids.len(), n)?;
    let block = engine.block_rows(threads).max(1);
    let tick = |k: usize| control.advance(k as u64);
    for (chunk, out) in ids
        .chunks(block)
        .zip(d.as_mut_slice().chunks_mut(block * n.max(1)))
    {
        control.check()?;
        out.copy_from_slice(&engine.rows(chunk, &tick)?);
    }
    tracing::debug!(rows = ids.len(), cols = n, mib = matrix_bytes(ids.len(), n) >> 20, engine = %engine.describe(), "distance rows");
    Ok((ids, d))
}
