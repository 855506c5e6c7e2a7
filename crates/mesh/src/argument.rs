//! Mesh arguments as the CLI and the viewer take them: a file path, or
//! `builtin:NAME[:RESOLUTION[:POSE]]` for a procedural shape.

use std::path::{Path, PathBuf};

use crate::error::{MeshError, Result};
use crate::io::{Format, LoadedMesh};
use crate::repair::{RawMesh, RepairOptions, repair};
use crate::shapes;

/// Default resolution of each built-in shape when none is given.
fn default_resolution(name: &str) -> usize {
    match name {
        "plane" => 32,
        "icosphere" => 20,
        "uvsphere" => 32,
        "cylinder" => 48,
        "torus" => 24,
        _ => 64,
    }
}

/// Loads a mesh argument (file or built-in shape) with the given repair options.
pub fn load_argument(arg: &Path, options: &RepairOptions) -> Result<LoadedMesh> {
    let s = arg.to_string_lossy();
    if let Some(spec) = s.strip_prefix("builtin:") {
        let mut parts = spec.split(':');
        let name = parts.next().unwrap_or_default();
        let res = match parts.next() {
            Some(r) => r
                .parse::<usize>()
                .map_err(|_| MeshError::invalid(format!("{s}: bad resolution {r:?}")))?,
            None => default_resolution(name),
        };
        let pose = match parts.next() {
            Some(p) => p
                .parse::<f64>()
                .map_err(|_| MeshError::invalid(format!("{s}: bad pose {p:?}")))?,
            None => 0.0,
        };
        let shape = shapes::build(name, res, pose)?;
        let n = shape.mesh.triangles.len();
        let raw = RawMesh {
            positions: shape.mesh.positions,
            triangles: shape.mesh.triangles,
            source_faces: n,
            polygons_triangulated: 0,
        };
        let (mesh, topology, report) = repair(raw, options, arg)?;
        return Ok(LoadedMesh {
            path: PathBuf::from(s.as_ref()),
            format: Format::Ply,
            mesh,
            topology,
            report,
        });
    }
    crate::io::load(arg, options)
}
