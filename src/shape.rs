//! [`Shape`]: a mesh with what the analyses need of it — its all-pairs geodesic distances, its
//! spectrum and its symmetry map for the orientation repair — each computed on first need and
//! kept, so every front end (CLI, viewer, Python) runs the same chain the same way.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use isoscope_analysis::{Control, SymmetryMap};
use isoscope_geodesic::{DistanceMatrix, MappedMatrix};
use isoscope_mesh::{LoadedMesh, RepairOptions, Topology, TriMesh};
use isoscope_spectral::{DistanceOperator, Kernel, LaplaceBeltrami, Spectrum, top_k};

use crate::error::{Error, Result};

/// Eigenpairs per shape unless asked otherwise (the correspondence grows its basis up to this).
pub const DEFAULT_K: usize = 20;

/// An all-pairs distance matrix held in memory or memory-mapped from a `.npy` file.
#[derive(Debug)]
pub enum Distances {
    /// In memory.
    Owned(DistanceMatrix),
    /// Mapped from a file (a cache), read in place.
    Mapped(MappedMatrix),
    /// Shared with the caller (the viewer keeps its matrices for its own use).
    Shared(Arc<DistanceMatrix>),
    /// Memory owned elsewhere (a numpy array), read in place.
    External(Box<dyn MatrixStorage>),
}

/// Row-major `f32` distances held by someone else (a numpy array kept alive by the binding).
pub trait MatrixStorage: Send + Sync + std::fmt::Debug {
    /// The entries, row-major.
    fn as_slice(&self) -> &[f32];
    /// (rows, columns).
    fn dims(&self) -> (usize, usize);
}

impl Distances {
    /// The row-major entries.
    pub fn as_slice(&self) -> &[f32] {
        match self {
            Distances::Owned(d) => d.as_slice(),
            Distances::Mapped(m) => m.as_slice(),
            Distances::Shared(d) => d.as_slice(),
            Distances::External(e) => e.as_slice(),
        }
    }

    /// (rows, columns).
    pub fn dims(&self) -> (usize, usize) {
        match self {
            Distances::Owned(d) => (d.rows(), d.cols()),
            Distances::Mapped(m) => (m.rows(), m.cols()),
            Distances::Shared(d) => (d.rows(), d.cols()),
            Distances::External(e) => e.dims(),
        }
    }
}

/// The self-maps a correspondence computes for a shape on first need and shares between its
/// pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SelfMap {
    /// The symmetry map of the orientation repair (a reflection).
    Mirror,
    /// The turn whose composition with each finalist of a correspondence joins the finalists (a
    /// rotation that keeps the orientation).
    Turn,
}

impl SelfMap {
    /// Both kinds.
    pub const ALL: [SelfMap; 2] = [SelfMap::Mirror, SelfMap::Turn];

    /// Its name in file names and messages.
    pub fn name(self) -> &'static str {
        match self {
            SelfMap::Mirror => "mirror",
            SelfMap::Turn => "turn",
        }
    }
}

/// A mesh with its lazily computed distances, spectrum and self-maps.
#[derive(Debug)]
pub struct Shape {
    /// A name for messages (the file path, or what the caller gave).
    pub name: String,
    /// The file it was read from, if any.
    pub path: Option<PathBuf>,
    /// The mesh (validated and repaired).
    pub mesh: TriMesh,
    /// Its connectivity.
    pub topology: Topology,
    distances: OnceLock<Distances>,
    spectrum: Mutex<Option<Arc<Spectrum>>>,
    symmetry: OnceLock<SymmetryMap>,
    turn: OnceLock<SymmetryMap>,
    laplace: OnceLock<LaplaceBeltrami>,
    coarse: Mutex<Option<Arc<crate::multires::Coarse>>>,
}

impl Shape {
    /// Reads, validates and repairs a mesh file or a `builtin:NAME[:RES[:POSE]]` shape.
    pub fn load(path: &Path, repair: &RepairOptions) -> Result<Shape> {
        Ok(Shape::from_loaded(isoscope_mesh::load_argument(
            path, repair,
        )?))
    }

    /// A loaded mesh, named after its path.
    pub fn from_loaded(m: LoadedMesh) -> Shape {
        Shape {
            name: m.path.display().to_string(),
            path: Some(m.path),
            mesh: m.mesh,
            topology: m.topology,
            distances: OnceLock::new(),
            spectrum: Mutex::new(None),
            symmetry: OnceLock::new(),
            turn: OnceLock::new(),
            laplace: OnceLock::new(),
            coarse: Mutex::new(None),
        }
    }

    /// A mesh from vertex positions and triangles (0-based), validated and repaired as a file's
    /// would be: finite coordinates, indices in range, then the mesh crate's repair (duplicate and
    /// degenerate faces dropped, non-manifold parts refused or split as it defines). `name`
    /// stands for the file in messages.
    pub fn from_arrays(
        name: impl Into<String>,
        positions: Vec<[f64; 3]>,
        triangles: &[[i64; 3]],
        repair: &RepairOptions,
    ) -> Result<Shape> {
        let name = name.into();
        let n = positions.len();
        if let Some((i, p)) = positions
            .iter()
            .enumerate()
            .find(|(_, p)| p.iter().any(|c| !c.is_finite()))
        {
            return Err(Error::Invalid(format!(
                "{name}: vertex {i} has a non-finite coordinate {p:?}"
            )));
        }
        let mut tris = Vec::with_capacity(triangles.len());
        for (f, t) in triangles.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v < 0 || v as u64 >= n as u64) {
                return Err(Error::Invalid(format!(
                    "{name}: face {f} refers to vertex {v}, out of range (0..{n})"
                )));
            }
            tris.push(t.map(|v| v as u32));
        }
        let raw = isoscope_mesh::RawMesh {
            positions,
            source_faces: tris.len(),
            triangles: tris,
            polygons_triangulated: 0,
        };
        let (mesh, topology, _) = isoscope_mesh::repair(raw, repair, Path::new(&name))?;
        Ok(Shape::from_parts(name, mesh, topology))
    }

    /// A mesh built in memory (already validated: `TriMesh` and `Topology` checked by the caller
    /// or by [`isoscope_mesh::repair`]).
    pub fn from_mesh(name: impl Into<String>, mesh: TriMesh) -> Shape {
        let topology = Topology::build(&mesh);
        Shape::from_parts(name, mesh, topology)
    }

    /// A mesh with its connectivity built already.
    pub fn from_parts(name: impl Into<String>, mesh: TriMesh, topology: Topology) -> Shape {
        Shape {
            name: name.into(),
            path: None,
            mesh,
            topology,
            distances: OnceLock::new(),
            spectrum: Mutex::new(None),
            symmetry: OnceLock::new(),
            turn: OnceLock::new(),
            laplace: OnceLock::new(),
            coarse: Mutex::new(None),
        }
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.mesh.vertex_count()
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        self.mesh.total_area()
    }

    /// Gives the shape its distance matrix (checked n×n); an error if it has one already.
    pub fn set_distances(&self, d: Distances) -> Result<()> {
        let n = self.vertex_count();
        let (r, c) = d.dims();
        if (r, c) != (n, n) {
            return Err(Error::Invalid(format!(
                "{}: a {r}×{c} distance matrix for a mesh of {n} vertices",
                self.name
            )));
        }
        self.distances
            .set(d)
            .map_err(|_| Error::Invalid(format!("{}: distances given twice", self.name)))
    }

    /// Reads the distance matrix from a `.npy` file (`map`: memory-mapped instead of read).
    pub fn read_distances(&self, path: &Path, map: bool) -> Result<()> {
        let d = if map {
            Distances::Mapped(MappedMatrix::open(path)?)
        } else {
            Distances::Owned(DistanceMatrix::read_npy(path)?)
        };
        let n = self.vertex_count();
        let (r, c) = d.dims();
        if (r, c) != (n, n) {
            return Err(Error::Invalid(format!(
                "{}: a {r}×{c} matrix for a mesh of {n} vertices",
                path.display()
            )));
        }
        self.set_distances(d)
    }

    /// Its decimation to about `vertices` vertices for multi-resolution analyses
    /// ([`crate::multires`]), made on first need and kept (with its own distances and spectrum)
    /// while the same size is asked for.
    pub fn coarse(&self, vertices: usize) -> Result<Arc<crate::multires::Coarse>> {
        let mut held = self.coarse.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(c) = held.as_ref().filter(|c| c.target == vertices) {
            return Ok(c.clone());
        }
        let c = Arc::new(crate::multires::Coarse::of(self, vertices)?);
        *held = Some(c.clone());
        Ok(c)
    }

    /// Its self-map of that kind, if a correspondence computed it (or it was given).
    pub fn self_map(&self, kind: SelfMap) -> Option<&SymmetryMap> {
        self.cell(kind).get()
    }

    /// Gives the shape its self-map of that kind, computed elsewhere (checked: one image per
    /// vertex, each a vertex); ignored when it already has one.
    pub fn set_self_map(&self, kind: SelfMap, s: SymmetryMap) -> Result<()> {
        let n = self.vertex_count();
        if s.map.len() != n || s.map.iter().any(|&v| v as usize >= n) {
            return Err(Error::Invalid(format!(
                "{}: a {} map of {} images for a mesh of {n} vertices",
                self.name,
                kind.name(),
                s.map.len()
            )));
        }
        let _ = self.cell(kind).set(s);
        Ok(())
    }

    /// Its Laplace–Beltrami basis, if a correspondence's ZoomOut computed it (or it was given).
    pub fn laplace_basis(&self) -> Option<&LaplaceBeltrami> {
        self.laplace.get()
    }

    /// Gives the shape a Laplace–Beltrami basis of at least `k` eigenpairs (at most its vertex
    /// count), computed now unless it has one: what a correspondence's ZoomOut reads, computed
    /// beforehand beside other work. A smaller basis held already stays (the ZoomOut then
    /// computes its own).
    pub fn ensure_laplace_basis(&self, k: usize) -> Result<()> {
        let k = k.min(self.vertex_count());
        if k == 0 || self.laplace.get().is_some() {
            return Ok(());
        }
        // Computed into the cell as ZoomOut would (it is empty: the basis is kept there).
        isoscope_analysis::laplace_basis_in(Some(&self.laplace), &self.mesh, k)
            .map_err(|e| Error::Invalid(format!("{}: {e}", self.name)))?;
        Ok(())
    }

    /// [`Shape::ensure_laplace_basis`] ahead of a correspondence's ZoomOut, where a failure is
    /// not fatal: it is logged, and ZoomOut tries again and goes without the bases, with a
    /// warning.
    pub fn prefetch_laplace_basis(&self, k: usize) {
        if let Err(e) = self.ensure_laplace_basis(k) {
            tracing::debug!("Laplace–Beltrami basis ahead of ZoomOut: {e}");
        }
    }

    /// Gives the shape its Laplace–Beltrami eigenpairs, computed elsewhere (checked: n entries
    /// per eigenvector); ignored when it already has a basis.
    pub fn set_laplace_basis(&self, basis: Spectrum) -> Result<()> {
        let lb = LaplaceBeltrami::from_basis(&self.mesh, basis)
            .map_err(|e| Error::Invalid(format!("{}: {e}", self.name)))?;
        let _ = self.laplace.set(lb);
        Ok(())
    }

    /// The cell holding its self-map of that kind.
    fn cell(&self, kind: SelfMap) -> &OnceLock<SymmetryMap> {
        match kind {
            SelfMap::Mirror => &self.symmetry,
            SelfMap::Turn => &self.turn,
        }
    }

    /// The distances if known, without computing them.
    pub fn distances_if_known(&self) -> Option<&Distances> {
        self.distances.get()
    }

    /// The all-pairs distances, computed on first need ([`crate::distances::all_pairs`]).
    pub fn distances(&self, control: &dyn Control) -> Result<&Distances> {
        if let Some(d) = self.distances.get() {
            return Ok(d);
        }
        let d = crate::distances::all_pairs(&self.mesh, &self.topology, control)?;
        // Another thread may have set it meanwhile: either matrix is the same.
        let _ = self.distances.set(Distances::Owned(d));
        Ok(self.distances.get().expect("just set"))
    }

    /// Gives the shape a spectrum computed elsewhere (checked: n entries per eigenvector).
    pub fn set_spectrum(&self, s: impl Into<Arc<Spectrum>>) -> Result<()> {
        let s = s.into();
        if s.n != self.vertex_count() {
            return Err(Error::Invalid(format!(
                "{}: a spectrum of order {} for a mesh of {} vertices",
                self.name,
                s.n,
                self.vertex_count()
            )));
        }
        *self.spectrum.lock().unwrap_or_else(|p| p.into_inner()) = Some(s);
        Ok(())
    }

    /// The top-`k` eigenpairs of the raw D_g (|λ| descending), computed on first need (and again
    /// when a different `k` is asked for).
    pub fn spectrum(&self, k: usize, control: &dyn Control) -> Result<Arc<Spectrum>> {
        if let Some(s) = self.cached_spectrum(k) {
            return Ok(s);
        }
        let d = self.distances(control)?;
        control.check()?;
        control.stage("eigenpairs of D_g");
        let s = Arc::new(spectrum_of(
            d.as_slice(),
            self.vertex_count(),
            k,
            &self.name,
        )?);
        *self.spectrum.lock().unwrap_or_else(|p| p.into_inner()) = Some(s.clone());
        Ok(s)
    }

    fn cached_spectrum(&self, k: usize) -> Option<Arc<Spectrum>> {
        let held = self.spectrum.lock().unwrap_or_else(|p| p.into_inner());
        held.as_ref().filter(|s| s.values.len() == k).cloned()
    }

    /// The shape as the analyses take it, with `spectrum` (distances computed if needed).
    pub fn as_analysed<'a>(
        &'a self,
        spectrum: &'a Spectrum,
        control: &dyn Control,
    ) -> Result<isoscope_analysis::Shape<'a>> {
        Ok(isoscope_analysis::Shape {
            distances: self.distances(control)?.as_slice(),
            spectrum,
            area: self.area(),
            surface: Some(&self.mesh),
            symmetry: Some(&self.symmetry),
            turn: Some(&self.turn),
            laplace: Some(&self.laplace),
        })
    }
}

/// Top-`k` eigenpairs of the raw kernel of the n×n matrix `d` (read in place); `what` names the
/// shape in errors.
pub fn spectrum_of(d: &[f32], n: usize, k: usize, what: &str) -> Result<Spectrum> {
    if k == 0 || k > n {
        return Err(Error::Invalid(format!(
            "{what}: k = {k} eigenpairs, between 1 and {n}"
        )));
    }
    let op = DistanceOperator::new(d, n, Kernel::Raw)
        .map_err(|e| Error::Invalid(format!("{what}: {e}")))?;
    Ok(top_k(&op, k, 1e-10)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_laplace_beltrami_basis_asked_for_ahead_is_the_one_computed_and_is_kept() {
        let shape = Shape::load(Path::new("builtin:creature:24"), &Default::default()).unwrap();
        assert!(shape.laplace_basis().is_none());
        shape.ensure_laplace_basis(0).unwrap();
        assert!(shape.laplace_basis().is_none(), "0 asks for none");
        shape.ensure_laplace_basis(10).unwrap();
        let direct = isoscope_spectral::laplace_beltrami(&shape.mesh, 10, 1e-10).unwrap();
        assert_eq!(shape.laplace_basis(), Some(&direct));
        // Held already: a later request does not replace it.
        shape.ensure_laplace_basis(12).unwrap();
        assert_eq!(shape.laplace_basis().map(LaplaceBeltrami::k), Some(10));
        // Prefetched ahead of a correspondence: the same basis in the cell.
        let ahead = Shape::load(Path::new("builtin:creature:24"), &Default::default()).unwrap();
        ahead.prefetch_laplace_basis(10);
        assert_eq!(ahead.laplace_basis(), Some(&direct));
        // Capped at the vertex count.
        let small = Shape::load(Path::new("builtin:creature:24"), &Default::default()).unwrap();
        small.ensure_laplace_basis(usize::MAX).unwrap();
        assert_eq!(
            small.laplace_basis().map(LaplaceBeltrami::k),
            Some(small.vertex_count())
        );
    }
}
