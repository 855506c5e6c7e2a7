//! The computations the viewer runs in the background, and what they send back: distance
//! matrices (CPU FIM, cancellable between row blocks), spectra, symmetry maps, correspondences
//! with stable regions, and single geodesic fields for a click.

use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope_analysis::{
    Correspondence, CorrespondenceOptions, Shape, StableOptions, StableRegions, SymmetryMap,
    SymmetryOptions, correspond_with, stable_regions, symmetry_map_with,
};
use isoscope_geodesic::{DistanceMatrix, FimOptions, FimSolver};
use isoscope_mesh::{Topology, TriMesh};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, top_k};

use crate::jobs::{Cancelled, Progress};

/// Eigenpairs computed per shape (the panels show the first ones).
pub const SPECTRUM_K: usize = 20;

/// A result sent from a job to the UI.
pub enum Outcome {
    /// The all-pairs matrix of shape `shape`.
    Distances {
        /// Which shape.
        shape: usize,
        /// Its distances.
        matrix: Arc<DistanceMatrix>,
    },
    /// The spectrum of shape `shape`.
    Spectrum {
        /// Which shape.
        shape: usize,
        /// Its top eigenpairs.
        spectrum: Arc<Spectrum>,
    },
    /// The symmetry map of shape `shape`.
    Symmetry {
        /// Which shape.
        shape: usize,
        /// The map and its measures.
        map: Arc<SymmetryMap>,
    },
    /// The correspondence from shape 0 to shape 1 and its stable regions.
    Correspondence {
        /// The map and its measures.
        result: Arc<Correspondence>,
        /// Stable regions with the default ε.
        stable: Arc<StableRegions>,
    },
    /// A distance field from a click.
    Geodesic {
        /// Which shape.
        shape: usize,
        /// Its sources.
        sources: Vec<u32>,
        /// Distance to the nearest source, per vertex.
        field: Vec<f32>,
        /// Which engine computed it.
        engine: String,
        /// When the click happened.
        clicked: Instant,
    },
    /// The job failed.
    Failed(String),
    /// The job was cancelled.
    Cancelled,
}

/// What a job needs to know about a shape (cheap clones of what is already computed).
#[derive(Clone)]
pub struct ShapeInput {
    /// Index of the shape.
    pub index: usize,
    /// Its name, for messages.
    pub name: String,
    /// The mesh.
    pub mesh: Arc<TriMesh>,
    /// Its connectivity.
    pub topology: Arc<Topology>,
    /// Distances, if computed.
    pub distances: Option<Arc<DistanceMatrix>>,
    /// Spectrum, if computed.
    pub spectrum: Option<Arc<Spectrum>>,
}

/// The symmetrised all-pairs matrix, refused up front when it does not fit, computed in row
/// blocks so that a cancel takes effect within one block.
pub fn distance_matrix(
    mesh: &TriMesh,
    topology: &Topology,
    progress: &Progress,
) -> Result<DistanceMatrix> {
    let n = mesh.vertex_count();
    let mut d = DistanceMatrix::zeros(n, n)?;
    let solver = FimSolver::new(mesh, topology, FimOptions::default());
    progress.stage("geodesic distances (CPU FIM)", n as u64);
    let block = 512;
    let all: Vec<u32> = (0..n as u32).collect();
    for (b, sources) in all.chunks(block).enumerate() {
        progress.check()?;
        let rows = &mut d.as_mut_slice()[b * block * n..(b * block + sources.len()) * n];
        solver.solve_rows_into(sources, rows, &|k| progress.advance(k as u64));
    }
    d.symmetrize();
    Ok(d)
}

/// Top [`SPECTRUM_K`] eigenpairs of the raw D_g.
pub fn spectrum(d: &DistanceMatrix, progress: &Progress) -> Result<Spectrum> {
    let n = d.rows();
    progress.stage("eigenpairs of D_g", 0);
    let op = DistanceOperator::new(d.as_slice(), n, Kernel::Raw)?;
    top_k(&op, SPECTRUM_K.min(n), 1e-10).context("eigensolver")
}

/// Distances and spectrum of a shape, computing (and sending) what is missing.
pub fn analyse(
    shape: &ShapeInput,
    progress: &Progress,
    tx: &Sender<Outcome>,
) -> Result<(Arc<DistanceMatrix>, Arc<Spectrum>)> {
    let d = match &shape.distances {
        Some(d) => d.clone(),
        None => {
            let d = Arc::new(
                distance_matrix(&shape.mesh, &shape.topology, progress)
                    .with_context(|| format!("distances of {}", shape.name))?,
            );
            let _ = tx.send(Outcome::Distances {
                shape: shape.index,
                matrix: d.clone(),
            });
            d
        }
    };
    progress.check()?;
    let s = match &shape.spectrum {
        Some(s) => s.clone(),
        None => {
            let s = Arc::new(
                spectrum(&d, progress).with_context(|| format!("spectrum of {}", shape.name))?,
            );
            let _ = tx.send(Outcome::Spectrum {
                shape: shape.index,
                spectrum: s.clone(),
            });
            s
        }
    };
    Ok((d, s))
}

/// The intrinsic symmetry map of a shape.
pub fn symmetry(shape: &ShapeInput, progress: &Progress, tx: &Sender<Outcome>) -> Result<()> {
    let (d, s) = analyse(shape, progress, tx)?;
    progress.check()?;
    progress.stage("symmetry map", 0);
    let map = symmetry_map_with(
        d.as_slice(),
        &s,
        Some(&*shape.mesh),
        SymmetryOptions::for_symmetry(),
        progress,
    )
    .map_err(|_| Cancelled)?;
    let _ = tx.send(Outcome::Symmetry {
        shape: shape.index,
        map: Arc::new(map),
    });
    Ok(())
}

/// The correspondence X → Y and its stable regions (the defaults of `isoscope stable`: ε from
/// Y's spectrum, local distortion on rings of 0.1 √area(X)).
pub fn correspondence(
    x: &ShapeInput,
    y: &ShapeInput,
    progress: &Progress,
    tx: &Sender<Outcome>,
) -> Result<()> {
    let (dx, sx) = analyse(x, progress, tx)?;
    let (dy, sy) = analyse(y, progress, tx)?;
    progress.check()?;
    progress.stage("correspondence", 0);
    let (ax, ay) = (x.mesh.total_area(), y.mesh.total_area());
    let result = correspond_with(
        Shape {
            distances: dx.as_slice(),
            spectrum: &sx,
            area: ax,
            surface: Some(&*x.mesh),
            symmetry: None,
        },
        Shape {
            distances: dy.as_slice(),
            spectrum: &sy,
            area: ay,
            surface: Some(&*y.mesh),
            symmetry: None,
        },
        CorrespondenceOptions::default(),
        progress,
    )
    .map_err(|_| Cancelled)?;
    let stable = stable_regions(
        dx.as_slice(),
        dy.as_slice(),
        &sy,
        &result.map,
        &result.stability,
        StableOptions::for_areas(ax, ay),
    );
    let _ = tx.send(Outcome::Correspondence {
        result: Arc::new(result),
        stable: Arc::new(stable),
    });
    Ok(())
}
