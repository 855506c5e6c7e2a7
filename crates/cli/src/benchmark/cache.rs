//! Distance matrices cached per mesh by content: `CACHE/<stem>-<hash>.npy`, where the hash is
//! FNV-1a over the mesh (its file's bytes, or its positions and triangles), so an edited mesh gets
//! a new matrix and a rerun reuses every unchanged one; and the spectrum read from a cached
//! matrix in place.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_geodesic::MappedMatrix;
use isoscope_mesh::{Topology, TriMesh};
use isoscope_spectral::Spectrum;

use crate::commands::UsageError;

/// FNV-1a (64-bit) of `bytes`: stable across platforms and Rust versions.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The cache file of the matrix of the mesh at `mesh`.
pub fn matrix_path(cache: &Path, mesh: &Path) -> Result<PathBuf> {
    let bytes = std::fs::read(mesh).with_context(|| format!("{}: cannot read", mesh.display()))?;
    let stem = mesh
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Ok(cache.join(format!("{stem}-{:016x}.npy", fnv1a(&bytes))))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
