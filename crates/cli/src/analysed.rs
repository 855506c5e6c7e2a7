//! Loading a shape for the analyses through the pipeline ([`isoscope::Shape`]): the mesh, its
//! distances (computed, or read from a cached `D.npy`) and its spectrum, each stage timed.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::Shape;
use isoscope_mesh::RepairOptions;
use isoscope_spectral::Spectrum;

use crate::commands::UsageError;
use crate::progress::BarControl;

/// A shape with its distances and spectrum computed.
pub struct Analysed {
    /// The shape (mesh, distances).
    pub shape: Shape,
    /// Top-k eigenpairs of the raw D_g.
    pub spectrum: Arc<Spectrum>,
    /// Seconds spent loading the mesh, on its distance matrix (computed or read), on its
    /// spectrum and on its Laplace–Beltrami basis (0 where none was asked for).
    pub seconds: [f64; 4],
}

/// Loads a mesh argument (file or built-in shape) as a shape.
pub fn load(arg: &Path, repair: &RepairOptions) -> Result<Shape> {
    Ok(Shape::load(arg, repair)?)
}

/// Gives `shape` its distances: mapped from `cached` (checked square and of its size; read in
/// place, as a benchmark's cache is) or computed, with a progress line unless `quiet`.
pub fn ensure_distances(shape: &Shape, cached: Option<&Path>, quiet: bool) -> Result<()> {
    if let Some(path) = cached {
        shape
            .read_distances(path, true)
            .map_err(|e| UsageError(e.to_string()))?;
        return Ok(());
    }
    let control = BarControl::new(quiet);
    shape
        .distances(&control)
        .with_context(|| format!("distances of {}", shape.name))?;
    Ok(())
}

/// Loads both shapes of a pair analysis (`job`), checks the whole job against memory before any
/// distances are computed (both matrices, spectra, working set), then gives each its distances
/// and `k` eigenpairs.
pub fn analyse_pair(
    job: &str,
    (x, x_cached): (&Path, Option<&Path>),
    (y, y_cached): (&Path, Option<&Path>),
    k: usize,
    repair: &RepairOptions,
    quiet: bool,
) -> Result<(Analysed, Analysed)> {
    let (sx, lx) = load_checked(x, k, repair)?;
    let (sy, ly) = load_checked(y, k, repair)?;
    analyse_loaded(
        job,
        (sx, lx, x, x_cached),
        (sy, ly, y, y_cached),
        (k, 0),
        quiet,
    )
}

/// [`analyse_pair`] on shapes loaded already (`loaded`: the seconds their loading took), with
/// `laplace` Laplace–Beltrami eigenpairs each too (0: none; a correspondence's ZoomOut reads
/// them). The two shapes are prepared side by side, Y's progress hidden beside X's.
pub fn analyse_loaded(
    job: &str,
    (sx, lx, x, x_cached): (Shape, f64, &Path, Option<&Path>),
    (sy, ly, y, y_cached): (Shape, f64, &Path, Option<&Path>),
    (k, laplace): (usize, usize),
    quiet: bool,
) -> Result<(Analysed, Analysed)> {
    // Cached matrices first: a matrix held already is not counted again.
    let (rx, ry) = (read(&sx, x_cached, quiet)?, read(&sy, y_cached, quiet)?);
    isoscope::check_analysis(job, &[&sx, &sy])?;
    let (ax, ay) = rayon::join(
        || finish(sx, x, (k, laplace), [lx, rx], quiet),
        || finish(sy, y, (k, laplace), [ly, ry], true),
    );
    Ok((ax?, ay?))
}

/// One loaded shape (`loaded`: the seconds its loading took) given its distances (read from
/// `cached` or computed) and spectrum, for `job`.
pub fn analyse_one(
    job: &str,
    (shape, loaded, arg, cached): (Shape, f64, &Path, Option<&Path>),
    k: usize,
    quiet: bool,
) -> Result<Analysed> {
    let read = read(&shape, cached, quiet)?;
    isoscope::check_analysis(job, &[&shape])?;
    finish(shape, arg, (k, 0), [loaded, read], quiet)
}

/// Reads a cached matrix where one is given; the seconds it took (timed as the shape's
/// distances).
fn read(shape: &Shape, cached: Option<&Path>, quiet: bool) -> Result<f64> {
    let t = Instant::now();
    if cached.is_some() {
        ensure_distances(shape, cached, quiet)?;
    }
    Ok(t.elapsed().as_secs_f64())
}

/// Loads `arg` and checks `k` against its vertex count; returns the seconds it took.
pub fn load_checked(arg: &Path, k: usize, repair: &RepairOptions) -> Result<(Shape, f64)> {
    let t = Instant::now();
    let shape = load(arg, repair)?;
    let loaded = t.elapsed().as_secs_f64();
    let n = shape.vertex_count();
    if k == 0 || k > n {
        return Err(UsageError(format!("-k {k}: between 1 and {n} for {}", arg.display())).into());
    }
    Ok((shape, loaded))
}

/// Gives a loaded shape its distances (computed unless read already), spectrum of `k` pairs and
/// `laplace` Laplace–Beltrami eigenpairs (0: none), timed; `[loaded, read]` are the seconds its
/// loading and the reading of a cached matrix took.
fn finish(
    shape: Shape,
    arg: &Path,
    (k, laplace): (usize, usize),
    [loaded, read]: [f64; 2],
    quiet: bool,
) -> Result<Analysed> {
    // The Laplace–Beltrami basis needs no distances: it is computed first, on this thread,
    // while the distances' parallel work fills the other cores, so that its sequential parts
    // (the factorisation, the triangular solves, the orthogonalisations) leave no core idle at
    // the end (the stages' times overlap).
    let (basis, prepared) = rayon::join(
        || {
            let t = Instant::now();
            shape.prefetch_laplace_basis(laplace);
            t.elapsed().as_secs_f64()
        },
        || -> Result<_> {
            let t = Instant::now();
            ensure_distances(&shape, None, quiet)?;
            let measured = read + t.elapsed().as_secs_f64();
            let t = Instant::now();
            let spectrum = shape
                .spectrum(k, &isoscope::Unattended)
                .with_context(|| format!("eigensolver on {}", arg.display()))?;
            Ok((measured, spectrum, t.elapsed().as_secs_f64()))
        },
    );
    let (measured, spectrum, eigen) = prepared?;
    let seconds = [loaded, measured, eigen, basis];
    tracing::debug!(shape = %arg.display(), ?seconds, "load, distances, spectrum");
    Ok(Analysed {
        shape,
        spectrum,
        seconds,
    })
}
