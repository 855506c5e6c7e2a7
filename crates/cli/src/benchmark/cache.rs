//! Distance matrices cached per mesh: `CACHE/<stem>-<key>.npy`, the key covering the mesh's
//! content (its file's bytes, or its positions and triangles), the engine and the version of the
//! distance code ([`isoscope::cache`]), so an edited mesh or changed code gets a new matrix and a
//! rerun reuses every unchanged one; and the spectrum read from a cached matrix in place.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_geodesic::MappedMatrix;
use isoscope_mesh::{Topology, TriMesh};
use isoscope_spectral::Spectrum;

use crate::commands::UsageError;

/// The cache file of the matrix of the mesh at `mesh`.
pub fn matrix_path(cache: &Path, mesh: &Path) -> Result<PathBuf> {
    let stem = mesh
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(isoscope::cache::matrix_path(
        cache,
        &stem,
        isoscope::cache::file_key(mesh)?,
    ))
}

/// The top-`k` eigenpairs of `mesh`'s distance matrix cached at `matrix`: the matrix is computed
/// (CPU FIM, symmetrised) and written first when the file is absent, then memory-mapped and
/// decomposed in place. Returns the spectrum and the seconds spent computing the matrix (None
/// when it came from the cache); `what` names the shape in errors.
pub fn cached_spectrum(
    mesh: &TriMesh,
    topology: &Topology,
    matrix: &Path,
    k: usize,
    what: &str,
) -> Result<(Spectrum, Option<f64>)> {
    let computed = if matrix.is_file() {
        None
    } else {
        let t = Instant::now();
        isoscope::all_pairs(mesh, topology, &isoscope::Unattended)
            .with_context(|| format!("distances of {what}"))?
            .write_npy(matrix)?;
        Some(t.elapsed().as_secs_f64())
    };
    let n = mesh.vertex_count();
    let mapped = MappedMatrix::open(matrix)?;
    if mapped.rows() != n || mapped.cols() != n {
        return Err(UsageError(format!(
            "{}: a {}×{} matrix for {n} vertices (delete it to recompute)",
            matrix.display(),
            mapped.rows(),
            mapped.cols(),
        ))
        .into());
    }
    let spectrum = isoscope::spectrum_of(mapped.as_slice(), n, k.min(n), what)?;
    Ok((spectrum, computed))
}
