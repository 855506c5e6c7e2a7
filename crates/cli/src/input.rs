//! Mesh arguments: a file path, or `builtin:NAME[:RESOLUTION[:POSE]]` for a procedural shape.

use std::path::Path;

use anyhow::Result;
use isoscope_mesh::LoadedMesh;
use isoscope_mesh::repair::RepairOptions;

/// Loads a mesh argument (file or built-in shape) with the given repair options.
pub fn load(arg: &Path, options: &RepairOptions) -> Result<LoadedMesh> {
    Ok(isoscope_mesh::load_argument(arg, options)?)
}
