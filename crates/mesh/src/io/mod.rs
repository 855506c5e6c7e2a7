//! Mesh files: format detection by extension, reading with validation and repair, atomic writing.

pub mod gltf;
pub mod ids;
pub mod obj;
pub mod off;
pub mod ply;
mod text;

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{MeshError, Result};
use crate::repair::{RawMesh, RepairOptions, RepairReport, repair};
use crate::topology::Topology;
use crate::trimesh::TriMesh;
pub use ids::{check_ids, read_ids};
pub use ply::{PlyOptions, VertexField};

/// A mesh file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum Format {
    /// Geomview OFF (ASCII).
    Off,
    /// Wavefront OBJ.
    Obj,
    /// Stanford PLY (ASCII or binary).
    Ply,
    /// glTF 2.0 JSON (`.gltf`).
    Gltf,
    /// glTF 2.0 binary (`.glb`).
    Glb,
}

impl Format {
    /// The format named by a file's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        Ok(match ext.as_str() {
            "off" => Format::Off,
            "obj" => Format::Obj,
            "ply" => Format::Ply,
            "gltf" => Format::Gltf,
            "glb" => Format::Glb,
            _ => {
                return Err(MeshError::UnknownFormat {
                    path: path.to_path_buf(),
                    ext,
                });
            }
        })
    }
}

/// Reads a file's bytes, naming the file on failure.
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(|source| MeshError::Io {
        path: path.to_path_buf(),
        message: "cannot read",
        source,
    })
}

/// Parses mesh bytes in a given format without repairing anything.
pub fn parse(bytes: &[u8], format: Format, path: &Path) -> Result<RawMesh> {
    match format {
        Format::Off => off::read(bytes, path),
        Format::Obj => obj::read(bytes, path),
        Format::Ply => ply::read(bytes, path),
        Format::Gltf | Format::Glb => gltf::read(bytes, path),
    }
}

/// Reads a mesh file without repairing anything (indices are in range, coordinates finite).
pub fn read_raw(path: &Path) -> Result<RawMesh> {
    let format = Format::from_path(path)?;
    let bytes = read_bytes(path)?;
    parse(&bytes, format, path)
}

/// A mesh read from a file, repaired, with its topology and the report of what was changed.
#[derive(Debug, Clone)]
pub struct LoadedMesh {
    /// Where it came from.
    pub path: PathBuf,
    /// The file's format.
    pub format: Format,
    /// The repaired mesh.
    pub mesh: TriMesh,
    /// Its connectivity.
    pub topology: Topology,
    /// What repair found and changed.
    pub report: RepairReport,
}

/// Reads, validates and repairs a mesh file.
pub fn load(path: &Path, options: &RepairOptions) -> Result<LoadedMesh> {
    load_inner(path, options, false).map(|(m, _)| m)
}

/// [`load`], and for a PLY each scalar vertex property (not position, normal or colour) as a
/// field, parsed in the same pass; none when repair dropped vertices (the file's vertex order
/// would no longer be the mesh's).
pub fn load_with_fields(
    path: &Path,
    options: &RepairOptions,
) -> Result<(LoadedMesh, Vec<VertexField>)> {
    load_inner(path, options, true)
}

fn load_inner(
    path: &Path,
    options: &RepairOptions,
    with_fields: bool,
) -> Result<(LoadedMesh, Vec<VertexField>)> {
    let format = Format::from_path(path)?;
    let bytes = read_bytes(path)?;
    let (raw, fields) = if with_fields && format == Format::Ply {
        ply::read_with_fields(&bytes, path)?
    } else {
        (parse(&bytes, format, path)?, Vec::new())
    };
    drop(bytes);
    let file_vertices = raw.positions.len();
    let (mesh, topology, report) = repair(raw, options, path)?;
    tracing::debug!(
        path = %path.display(),
        vertices = mesh.vertex_count(),
        triangles = mesh.triangle_count(),
        "loaded mesh"
    );
    let fields = if mesh.vertex_count() == file_vertices {
        fields
    } else {
        Vec::new()
    };
    Ok((
        LoadedMesh {
            path: path.to_path_buf(),
            format,
            mesh,
            topology,
            report,
        },
        fields,
    ))
}

/// What to write beside the geometry.
#[derive(Debug, Clone, Default)]
pub struct SaveOptions {
    /// Named per-vertex scalars (PLY only).
    pub fields: Vec<VertexField>,
    /// Per-vertex RGB colours (PLY only).
    pub colors: Option<Vec<[u8; 3]>>,
    /// PLY encoding options.
    pub ply: PlyOptions,
}

/// Writes `mesh` to `path` in the format of its extension, atomically (temp file, then rename).
pub fn save(path: &Path, mesh: &TriMesh, options: &SaveOptions) -> Result<()> {
    let format = Format::from_path(path)?;
    if format != Format::Ply && (!options.fields.is_empty() || options.colors.is_some()) {
        return Err(MeshError::invalid(format!(
            "{}: per-vertex fields and colours can only be written to PLY",
            path.display()
        )));
    }
    atomic_write(path, |w| match format {
        Format::Off => off::write(mesh, w),
        Format::Obj => obj::write(mesh, w),
        Format::Ply => ply::write(
            mesh,
            &options.fields,
            options.colors.as_deref(),
            options.ply,
            w,
        ),
        Format::Gltf => gltf::write_gltf(mesh, w),
        Format::Glb => gltf::write_glb(mesh, w),
    })
}

/// Writes a file through a temporary sibling and renames it into place, so that a failure never
/// leaves a partial file at `path`.
pub fn atomic_write(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let io_err = |message, source| MeshError::Io {
        path: path.to_path_buf(),
        message,
        source,
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    // Unique per process and call: threads of one process may write the same path at once.
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp-{}-{call}", std::process::id()));
    let result = (|| {
        let file = fs::File::create(&tmp)?;
        let mut w = BufWriter::new(file);
        body(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(if e.kind() == std::io::ErrorKind::InvalidInput {
            MeshError::invalid(format!("{}: {e}", path.display()))
        } else {
            io_err("cannot write", e)
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_extension_is_an_error() {
        let e = Format::from_path(Path::new("a/b.stl"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("b.stl") && e.contains("unknown mesh format"),
            "{e}"
        );
        assert_eq!(Format::from_path(Path::new("X.PLY")).unwrap(), Format::Ply);
    }

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("m.ply");
        let mesh = TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]);
        let bad = SaveOptions {
            fields: vec![VertexField {
                name: "f".into(),
                values: vec![1.0],
            }],
            ..Default::default()
        };
        assert!(save(&path, &mesh, &bad).is_err());
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 0);
        save(&path, &mesh, &SaveOptions::default()).unwrap();
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
