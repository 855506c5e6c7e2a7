//! Command-line arguments of the viewer (`isoscope-viewer …`, also started as `isoscope view …`).

use std::path::PathBuf;

/// Arguments of the viewer.
#[derive(Debug, Clone, clap::Parser)]
#[command(
    name = "isoscope-viewer",
    version,
    about = "View meshes, fields, spectra, symmetry and correspondence maps"
)]
pub struct Args {
    /// The mesh (OFF, OBJ, PLY, glTF, or builtin:NAME[:RES[:POSE]]); a second one for correspondence.
    pub meshes: Vec<PathBuf>,
    /// Per-vertex fields: `.npz` arrays or PLY scalar properties (each file goes to the first
    /// mesh with its vertex count).
    #[arg(long = "fields")]
    pub fields: Vec<PathBuf>,
    /// Cached distance matrices (`.npy`, n × n): the first for the first mesh, the second for the second.
    #[arg(long = "distances")]
    pub distances: Vec<PathBuf>,
    /// Ground truth of the correspondence: `identity` or `A.vts,B.vts` (1-based lists of
    /// corresponding vertices of the two meshes).
    #[arg(long)]
    pub gt: Option<String>,
    /// Save a screenshot of the 3D view to this PNG after the first frames, then exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Size of `--screenshot` (and of the window), WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x800")]
    pub size: String,
    /// Draw this many frames as fast as possible, print the mean frame time and exit (a
    /// benchmark of the whole window: 3D pass, UI and presentation).
    #[arg(long)]
    pub measure_frames: Option<u32>,
    /// The meshes' up axis: y (FAUST, most tools) or z (TOSCA).
    #[arg(long, default_value = "y", value_parser = ["y", "z"])]
    pub up: String,
    /// Open this panel first: geodesics, spectrum, symmetry, correspondence, stable.
    #[arg(long)]
    pub panel: Option<String>,
}

impl Default for Args {
    fn default() -> Self {
        Args {
            meshes: Vec::new(),
            fields: Vec::new(),
            distances: Vec::new(),
            gt: None,
            screenshot: None,
            size: "1280x800".into(),
            measure_frames: None,
            up: "y".into(),
            panel: None,
        }
    }
}

impl Args {
    /// `--size` as (width, height).
    pub fn size(&self) -> anyhow::Result<(u32, u32)> {
        isoscope_render::image::parse_size(&self.size)
            .ok_or_else(|| anyhow::anyhow!("--size {}: WIDTHxHEIGHT, sides 16 to 8192", self.size))
    }
}
