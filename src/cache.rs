//! Keys for cached results: the content of the mesh, the options and the version of the code
//! that produced them ([`code_version`]), so a cache never hands back a result of other inputs,
//! other settings or older code; and the distance matrices cached under those keys.

use std::path::{Path, PathBuf};
use std::time::Instant;

use isoscope_analysis::Control;
use isoscope_mesh::TriMesh;

use crate::error::{Error, Result};
use crate::shape::{SelfMap, Shape};

/// Versions of the code behind each kind of result: hashes of its sources, made at build time.
pub mod code_version {
    include!(concat!(env!("OUT_DIR"), "/code_version.rs"));
}

/// FNV-1a (64-bit) of `bytes`: stable across platforms and Rust versions.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The content hash of a mesh in memory (positions and triangles).
pub fn mesh_key(m: &TriMesh) -> u64 {
    let mut bytes = Vec::with_capacity(m.positions.len() * 24 + m.triangles.len() * 12);
    for p in &m.positions {
        for c in p {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in &m.triangles {
        for i in t {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
    }
    fnv1a(&bytes)
}

/// The content hash of a mesh file (its bytes).
pub fn file_key(path: &Path) -> Result<u64> {
    let bytes = std::fs::read(path).map_err(|e| {
        Error::Mesh(isoscope_mesh::MeshError::Io {
            path: path.to_path_buf(),
            message: "cannot read",
            source: e,
        })
    })?;
    Ok(fnv1a(&bytes))
}

/// Where the all-pairs matrix of a mesh whose content hash is `content` lives in `dir`:
/// `<stem>-<key>.npy`, the key covering the content, the engine (fast marching with symmetric
/// reuse) and the distance code's version.
pub fn matrix_path(dir: &Path, stem: &str, content: u64) -> PathBuf {
    let key = format!("{content:016x} fmm-all-pairs {}", code_version::DISTANCES);
    keyed_path(dir, stem, &key, ".npy")
}

/// `dir/<stem>-<hash of key><tail>`: the one naming of every cached file.
fn keyed_path(dir: &Path, stem: &str, key: &str, tail: &str) -> PathBuf {
    dir.join(format!("{stem}-{:016x}{tail}", fnv1a(key.as_bytes())))
}

/// Gives `shape` its all-pairs matrix from the cache folder `dir` (memory-mapped, read in
/// place): computed and written there first ([`matrix_path`] of `stem` and `content`, atomically)
/// when absent. Returns the seconds spent computing it, None when the cache had it.
pub fn cached_distances(
    shape: &Shape,
    dir: &Path,
    stem: &str,
    content: u64,
    control: &dyn Control,
) -> Result<Option<f64>> {
    let path = matrix_path(dir, stem, content);
    let computed = if path.is_file() {
        None
    } else {
        let t = Instant::now();
        crate::distances::all_pairs(&shape.mesh, &shape.topology, control)?.write_npy(&path)?;
        Some(t.elapsed().as_secs_f64())
    };
    shape.read_distances(&path, true).map_err(|e| match e {
        Error::Invalid(m) => Error::Invalid(format!("{m} (delete it to recompute)")),
        e => e,
    })?;
    Ok(computed)
}

/// Where the top-`k` spectrum of a mesh whose content hash is `content` lives in `dir`:
/// `<stem>-<key>-k<k>.npz`, the key covering the content, k and the spectral code's version.
pub fn spectrum_path(dir: &Path, stem: &str, content: u64, k: usize) -> PathBuf {
    let key = format!("{content:016x} raw top-{k} {}", code_version::SPECTRA);
    keyed_path(dir, stem, &key, &format!("-k{k}.npz"))
}

/// Gives `shape` its top-`k` spectrum from the cache folder `dir`, computed (from its
/// distances, which must be set or computable) and written there first, atomically, when
/// absent. Returns the seconds spent computing it, None when the cache had it.
pub fn cached_spectrum(
    shape: &Shape,
    dir: &Path,
    stem: &str,
    content: u64,
    k: usize,
    control: &dyn Control,
) -> Result<Option<f64>> {
    let path = spectrum_path(dir, stem, content, k);
    if path.is_file() {
        shape.set_spectrum(read_pairs(&path, k)?)?;
        return Ok(None);
    }
    let t = Instant::now();
    let s = shape.spectrum(k, control)?;
    isoscope_spectral::npz::write_spectrum(&path, &s)?;
    Ok(Some(t.elapsed().as_secs_f64()))
}

/// The `k` eigenpairs a cache file holds ([`isoscope_spectral::npz::write_spectrum`]); an error
/// that says to delete it where it cannot be read or holds another number.
fn read_pairs(path: &Path, k: usize) -> Result<isoscope_spectral::Spectrum> {
    let s = isoscope_spectral::npz::read_spectrum(path)
        .map_err(|e| Error::Invalid(format!("{e} (delete it to recompute)")))?;
    if s.k() != k {
        return Err(Error::Invalid(format!(
            "{}: {} eigenpairs, not {k} (delete it to recompute)",
            path.display(),
            s.k()
        )));
    }
    Ok(s)
}

/// Where a self-map (the orientation repair's symmetry map, the turn) of a mesh whose content
/// hash is `content` lives in `dir`: `<stem>-<key>-mirror.json` / `-turn.json`, the key covering
/// the content and the analyses' code.
pub fn self_map_path(dir: &Path, stem: &str, content: u64, kind: SelfMap) -> PathBuf {
    let key = format!("{content:016x} {} {}", kind.name(), code_version::ANALYSES);
    keyed_path(dir, stem, &key, &format!("-{}.json", kind.name()))
}

/// Gives `shape` its self-map of that kind from the cache folder `dir` when an earlier analysis
/// left it there ([`store_self_map`]), so pairs in other processes share it as pairs of one
/// process share the shape's. Returns whether it was there.
pub fn load_self_map(
    shape: &Shape,
    dir: &Path,
    stem: &str,
    content: u64,
    kind: SelfMap,
) -> Result<bool> {
    let path = self_map_path(dir, stem, content, kind);
    if shape.self_map(kind).is_some() || !path.is_file() {
        return Ok(false);
    }
    let bad =
        |m: String| Error::Invalid(format!("{}: {m} (delete it to recompute)", path.display()));
    let text = std::fs::read(&path).map_err(|e| bad(format!("cannot read ({e})")))?;
    let s = serde_json::from_slice(&text).map_err(|e| bad(e.to_string()))?;
    shape.set_self_map(kind, s)?;
    Ok(true)
}

/// Writes `shape`'s self-map of that kind into the cache folder `dir` (atomically) when it has
/// one and the cache does not. Returns whether it wrote it.
pub fn store_self_map(
    shape: &Shape,
    dir: &Path,
    stem: &str,
    content: u64,
    kind: SelfMap,
) -> Result<bool> {
    let path = self_map_path(dir, stem, content, kind);
    let Some(s) = shape.self_map(kind) else {
        return Ok(false);
    };
    if path.is_file() {
        return Ok(false);
    }
    let json = serde_json::to_vec(s).expect("a symmetry map serialises");
    isoscope_mesh::io::atomic_write(&path, |w| w.write_all(&json))?;
    Ok(true)
}

/// Where the first `k` Laplace–Beltrami eigenpairs of a mesh whose content hash is `content`
/// live in `dir` (the correspondence's ZoomOut basis): `<stem>-<key>-lb<k>.npz`, the key covering
/// the content, k and the spectral code's version.
pub fn laplace_path(dir: &Path, stem: &str, content: u64, k: usize) -> PathBuf {
    let key = format!(
        "{content:016x} laplace-beltrami {k} {}",
        code_version::SPECTRA
    );
    keyed_path(dir, stem, &key, &format!("-lb{k}.npz"))
}

/// Gives `shape` its first `k` Laplace–Beltrami eigenpairs from the cache folder `dir` when an
/// earlier analysis left them there ([`store_laplace`]). Returns whether they were there.
pub fn load_laplace(shape: &Shape, dir: &Path, stem: &str, content: u64, k: usize) -> Result<bool> {
    let path = laplace_path(dir, stem, content, k);
    if shape.laplace_basis().is_some() || !path.is_file() {
        return Ok(false);
    }
    shape
        .set_laplace_basis(read_pairs(&path, k)?)
        .map_err(|e| Error::Invalid(format!("{}: {e} (delete it to recompute)", path.display())))?;
    Ok(true)
}

/// Writes `shape`'s Laplace–Beltrami basis into the cache folder `dir` (atomically) when it has
/// one of `k` eigenpairs and the cache does not. Returns whether it wrote it.
pub fn store_laplace(
    shape: &Shape,
    dir: &Path,
    stem: &str,
    content: u64,
    k: usize,
) -> Result<bool> {
    let path = laplace_path(dir, stem, content, k);
    let Some(lb) = shape.laplace_basis().filter(|b| b.k() == k) else {
        return Ok(false);
    };
    if path.is_file() {
        return Ok(false);
    }
    isoscope_spectral::npz::write_spectrum(&path, &lb.basis)?;
    Ok(true)
}

/// A key for an analysis's results: the code version, the options as JSON and whatever else
/// decides them (`parts`: mesh content hashes, k, …).
pub fn results_key(options_json: &str, parts: &[u64]) -> u64 {
    let mut b = format!("{} {options_json}", code_version::ANALYSES).into_bytes();
    for p in parts {
        b.extend_from_slice(&p.to_le_bytes());
    }
    fnv1a(&b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_values_and_keys_that_change_with_their_inputs() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(code_version::DISTANCES.len(), 16, "built from the sources");
        let dir = Path::new("cache");
        assert_ne!(matrix_path(dir, "cat0", 1), matrix_path(dir, "cat0", 2));
        assert_ne!(
            spectrum_path(dir, "cat0", 1, 20),
            spectrum_path(dir, "cat0", 2, 20)
        );
        assert_ne!(
            spectrum_path(dir, "cat0", 1, 20),
            spectrum_path(dir, "cat0", 1, 10)
        );
        assert_ne!(results_key("{}", &[1]), results_key("{\"k0\":8}", &[1]));
        assert_ne!(results_key("{}", &[1]), results_key("{}", &[2]));
    }

    #[test]
    fn self_maps_come_back_from_the_cache_bit_for_bit_each_under_its_kind() {
        let dir = tempfile::tempdir().unwrap();
        let load = || Shape::load(Path::new("builtin:creature:24"), &Default::default()).unwrap();
        let (a, b) = (load(), load());
        let n = a.vertex_count();
        let s = isoscope_analysis::SymmetryMap {
            map: (0..n as u32).rev().collect(),
            signs: vec![1.0, -1.0],
            asymmetry: vec![0.1 + 0.2, 1.0 / 3.0],
            distortion: std::f64::consts::PI / 7.0,
            measure: (0..n).map(|i| (i as f64).sqrt() * 1e-3).collect(),
            epsilon: 1.0 / 7.0,
        };
        let (mirror, turn) = (SelfMap::Mirror, SelfMap::Turn);
        assert!(
            !store_self_map(&a, dir.path(), "c", 7, mirror).unwrap(),
            "nothing to store yet"
        );
        a.set_self_map(mirror, s.clone()).unwrap();
        assert!(store_self_map(&a, dir.path(), "c", 7, mirror).unwrap());
        assert!(
            !store_self_map(&a, dir.path(), "c", 7, turn).unwrap(),
            "no turn to store"
        );
        assert!(
            !load_self_map(&b, dir.path(), "c", 8, mirror).unwrap(),
            "another content's key"
        );
        assert!(
            !load_self_map(&b, dir.path(), "c", 7, turn).unwrap(),
            "another kind"
        );
        assert!(load_self_map(&b, dir.path(), "c", 7, mirror).unwrap());
        assert_eq!(b.self_map(mirror), Some(&s));
        assert_eq!(b.self_map(turn), None);
        let short = isoscope_analysis::SymmetryMap {
            map: vec![0; 3],
            ..s
        };
        assert!(load().set_self_map(SelfMap::Turn, short).is_err());
    }

    #[test]
    fn a_laplace_beltrami_basis_comes_back_from_the_cache_bit_for_bit_under_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let load = || Shape::load(Path::new("builtin:creature:24"), &Default::default()).unwrap();
        let (a, b) = (load(), load());
        let k = 12;
        assert!(
            !store_laplace(&a, dir.path(), "c", 7, k).unwrap(),
            "no basis yet"
        );
        let lb = isoscope_spectral::laplace_beltrami(&a.mesh, k, 1e-10).unwrap();
        a.set_laplace_basis(lb.basis.clone()).unwrap();
        assert!(
            !store_laplace(&a, dir.path(), "c", 7, k + 1).unwrap(),
            "another size"
        );
        assert!(store_laplace(&a, dir.path(), "c", 7, k).unwrap());
        assert!(
            !load_laplace(&b, dir.path(), "c", 8, k).unwrap(),
            "another content's key"
        );
        assert!(
            !load_laplace(&b, dir.path(), "c", 7, k + 1).unwrap(),
            "another size"
        );
        assert!(load_laplace(&b, dir.path(), "c", 7, k).unwrap());
        assert_eq!(b.laplace_basis(), Some(&lb));
        let other = Shape::load(Path::new("builtin:creature:28"), &Default::default()).unwrap();
        assert!(
            other.set_laplace_basis(lb.basis).is_err(),
            "a basis of another vertex count"
        );
    }
}
