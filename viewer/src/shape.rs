//! One loaded shape: the mesh, its fields, and what has been computed for it (distance matrix,
//! spectrum, symmetry map), plus its GPU buffers for drawing.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Result, bail};
use glam::Vec3;
use isoscope_analysis::symmetry::SymmetryMap;
use isoscope_geodesic::DistanceMatrix;
use isoscope_mesh::{RepairOptions, Topology, TriMesh};
use isoscope_render::{Colormap, GpuMesh};
use isoscope_spectral::Spectrum;

use isoscope_render::Field;

/// How the surface of a shape is coloured now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coloring {
    /// Plain grey.
    Plain,
    /// Field `index` of [`Shape::fields`] through a colormap over `range`.
    Field {
        /// Index into the field list.
        index: usize,
        /// Colormap.
        colormap: Colormap,
        /// Values at the ends of the colormap.
        range: (f32, f32),
    },
    /// The per-vertex colours in [`Shape::colors`].
    Colors,
}

/// A mesh and everything the viewer knows about it.
pub struct Shape {
    /// File name (or built-in shape name) shown in the UI.
    pub name: String,
    /// Where it was loaded from (none for a built-in shape).
    pub path: Option<PathBuf>,
    /// The mesh (after repair).
    pub mesh: TriMesh,
    /// Its connectivity.
    pub topology: Topology,
    /// Positions as f32, for picking.
    pub positions: Vec<Vec3>,
    /// Loaded and computed fields.
    pub fields: Vec<Field>,
    /// Per-vertex colours (sRGB), e.g. a colouring transferred through a map.
    pub colors: Option<Vec<[u8; 3]>>,
    /// How it is coloured.
    pub coloring: Coloring,
    /// Its all-pairs geodesic distances, once computed or loaded.
    pub distances: Option<Arc<DistanceMatrix>>,
    /// Top eigenpairs of D_g, once computed.
    pub spectrum: Option<Arc<Spectrum>>,
    /// Its intrinsic symmetry, once computed.
    pub symmetry: Option<Arc<SymmetryMap>>,
    /// GPU buffers (created on first draw).
    pub gpu: Option<GpuMesh>,
    /// The scalars or colours on the GPU are stale.
    pub dirty: bool,
}

impl Shape {
    /// A shape from a mesh already in memory.
    pub fn from_mesh(
        name: impl Into<String>,
        path: Option<PathBuf>,
        mesh: TriMesh,
        topology: Topology,
    ) -> Self {
        let positions = mesh
            .positions
            .iter()
            .map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32))
            .collect();
        Shape {
            name: name.into(),
            path,
            mesh,
            topology,
            positions,
            fields: Vec::new(),
            colors: None,
            coloring: Coloring::Plain,
            distances: None,
            spectrum: None,
            symmetry: None,
            gpu: None,
            dirty: true,
        }
    }

    /// Loads a mesh file (any format the mesh crate reads) or `builtin:NAME[:RES[:POSE]]`,
    /// repaired with the default options.
    /// A PLY's scalar vertex properties come with it as fields.
    pub fn load(path: &Path) -> Result<Self> {
        let options = RepairOptions::default();
        let (loaded, fields) = if path.is_file() {
            isoscope_mesh::load_with_fields(path, &options)?
        } else {
            (isoscope_mesh::load_argument(path, &options)?, Vec::new())
        };
        let name = path
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        let mut shape =
            Shape::from_mesh(name, Some(path.to_path_buf()), loaded.mesh, loaded.topology);
        if !fields.is_empty() {
            for f in fields {
                shape.set_field(Field::new(f.name, f.values));
            }
            shape.show_field(0);
        }
        Ok(shape)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.mesh.vertex_count()
    }

    /// Adds the fields of `path` (`.npz` or `.ply`), returning how many.
    pub fn add_fields_from(&mut self, path: &Path) -> Result<usize> {
        let fields = isoscope_render::read_fields(path, self.vertex_count())?;
        let k = fields.len();
        for f in fields {
            self.set_field(f);
        }
        Ok(k)
    }

    /// Reads a cached distance matrix for this shape (n × n `.npy`).
    pub fn load_distances(&mut self, path: &Path) -> Result<()> {
        let d = DistanceMatrix::read_npy(path)?;
        let n = self.vertex_count();
        if d.rows() != n || d.cols() != n {
            bail!(
                "{}: a {}×{} matrix for a mesh of {n} vertices",
                path.display(),
                d.rows(),
                d.cols()
            );
        }
        self.distances = Some(Arc::new(d));
        Ok(())
    }

    /// Adds `field`, replacing one of the same name; returns its index.
    pub fn set_field(&mut self, field: Field) -> usize {
        assert_eq!(field.values.len(), self.vertex_count(), "field length");
        let index = match self.fields.iter().position(|f| f.name == field.name) {
            Some(i) => {
                self.fields[i] = field;
                i
            }
            None => {
                self.fields.push(field);
                self.fields.len() - 1
            }
        };
        if let Coloring::Field { index: shown, .. } = self.coloring
            && shown == index
        {
            self.dirty = true;
        }
        index
    }

    /// Index of the field named `name`.
    pub fn field_index(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|f| f.name == name)
    }

    /// Shows field `index` with its default colormap and range.
    pub fn show_field(&mut self, index: usize) {
        if let Some(f) = self.fields.get(index) {
            self.coloring = Coloring::Field {
                index,
                colormap: f.default_colormap(),
                range: f.default_range(),
            };
            self.dirty = true;
        }
    }

    /// Adds or replaces `field` and shows it.
    pub fn show_new_field(&mut self, field: Field) -> usize {
        let i = self.set_field(field);
        self.show_field(i);
        i
    }

    /// The field shown now, if any.
    pub fn shown_field(&self) -> Option<&Field> {
        match self.coloring {
            Coloring::Field { index, .. } => self.fields.get(index),
            _ => None,
        }
    }

    /// Shows per-vertex colours.
    pub fn show_colors(&mut self, colors: Vec<[u8; 3]>) {
        assert_eq!(colors.len(), self.vertex_count(), "colour count");
        self.colors = Some(colors);
        self.coloring = Coloring::Colors;
        self.dirty = true;
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.mesh.total_area()
    }
}
