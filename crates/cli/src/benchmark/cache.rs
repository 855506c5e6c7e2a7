//! Distance matrices cached per mesh by content: `CACHE/<stem>-<hash>.npy`, where the hash is
//! FNV-1a over the mesh file's bytes, so an edited mesh gets a new matrix and a rerun reuses
//! every unchanged one.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
