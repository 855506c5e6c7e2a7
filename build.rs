//! Code versions for cache keys: a hash of the sources that decide each kind of result (comment
//! lines left out, so documentation edits keep the caches), so cached distance matrices and
//! analysis results are recomputed when the code that made them changes, with no hand-bumped
//! version string.

use std::path::{Path, PathBuf};

/// FNV-1a, 64-bit.
fn fnv1a(h: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(h, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn rust_files(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_file() {
        out.push(path.to_path_buf());
    } else if let Ok(entries) = std::fs::read_dir(path) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                rust_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs" || x == "wgsl") {
                out.push(p);
            }
        }
    }
}

/// The hash of every source under `parts` (relative to the workspace root), or "unknown".
fn version(root: &Path, parts: &[&str]) -> String {
    let mut files = Vec::new();
    for p in parts {
        let path = root.join(p);
        println!("cargo::rerun-if-changed={}", path.display());
        rust_files(&path, &mut files);
    }
    if files.is_empty() {
        return "unknown".into();
    }
    files.sort();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for f in &files {
        let rel = f.strip_prefix(root).unwrap_or(f);
        h = fnv1a(h, rel.to_string_lossy().as_bytes());
        let text = std::fs::read_to_string(f).unwrap_or_default();
        for line in text.lines().filter(|l| !l.trim_start().starts_with("//")) {
            h = fnv1a(h, line.as_bytes());
            h = fnv1a(h, b"\n");
        }
    }
    format!("{h:016x}")
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let distances = version(
        &root,
        &[
            "crates/mesh/src",
            "crates/geodesic/src",
            "src/distances.rs",
            "src/engine.rs",
        ],
    );
    let spectra = version(
        &root,
        &[
            "crates/mesh/src",
            "crates/geodesic/src",
            "crates/spectral/src",
            "src/distances.rs",
            "src/engine.rs",
            "src/shape.rs",
        ],
    );
    let analyses = version(
        &root,
        &[
            "crates/mesh/src",
            "crates/geodesic/src",
            "crates/spectral/src",
            "crates/analysis/src",
            "src",
        ],
    );
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("set by cargo"));
    std::fs::write(
        out.join("code_version.rs"),
        format!(
            "/// Hash of the code that computes distance matrices.\n\
             pub const DISTANCES: &str = \"{distances}\";\n\
             /// Hash of the code that computes spectra (and the distances).\n\
             pub const SPECTRA: &str = \"{spectra}\";\n\
             /// Hash of the code that computes spectra and analyses (and the distances).\n\
             pub const ANALYSES: &str = \"{analyses}\";\n"
        ),
    )
    .expect("write code_version.rs");
}
