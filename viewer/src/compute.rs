//! The computations the viewer runs in the background, and what they send back: distance
//! matrices (the pipeline's fast marching, cancellable between row blocks), spectra, symmetry maps, correspondences
//! with stable regions, and single geodesic fields for a click.

use std::sync::Arc;
use std::sync::mpsc::Sender;
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::{
    AnalysisError, Correspondence, CorrespondenceOptions, Distances, StableRegions, SymmetryMap,
    SymmetryOptions,
};
use isoscope_geodesic::DistanceMatrix;
use isoscope_mesh::{Topology, TriMesh};
use isoscope_spectral::Spectrum;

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

/// The pipeline's error as the job reports it: a cancel as [`Cancelled`], the rest with context.
fn lifted(e: isoscope::Error) -> anyhow::Error {
    match e {
        isoscope::Error::Cancelled | isoscope::Error::Analysis(AnalysisError::Cancelled) => {
            Cancelled.into()
        }
        e => e.into(),
    }
}

/// The all-pairs matrix as the CLI computes it ([`isoscope::all_pairs`]: fast marching with
/// symmetric reuse), refused up front when it does not fit, cancelled between blocks of rows.
pub fn distance_matrix(
    mesh: &TriMesh,
    topology: &Topology,
    progress: &Progress,
) -> Result<DistanceMatrix> {
    isoscope::all_pairs(mesh, topology, progress).map_err(lifted)
}

/// Top [`SPECTRUM_K`] eigenpairs of the raw D_g, as the CLI computes them.
pub fn spectrum(d: &DistanceMatrix, progress: &Progress) -> Result<Spectrum> {
    let n = d.rows();
    progress.stage("eigenpairs of D_g", 0);
    isoscope::spectrum_of(d.as_slice(), n, SPECTRUM_K.min(n), "the shape").map_err(lifted)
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

/// The pipeline's shape for a job: the viewer's mesh with the distances and spectrum it holds.
fn pipeline_shape(
    shape: &ShapeInput,
    d: Arc<DistanceMatrix>,
    s: Arc<Spectrum>,
) -> Result<isoscope::Shape> {
    let p = isoscope::Shape::from_parts(
        shape.name.clone(),
        (*shape.mesh).clone(),
        (*shape.topology).clone(),
    );
    p.set_distances(Distances::Shared(d)).map_err(lifted)?;
    p.set_spectrum(s).map_err(lifted)?;
    Ok(p)
}

/// The pipeline's shape for a job on decimations: the viewer's mesh alone.
fn bare_shape(shape: &ShapeInput) -> isoscope::Shape {
    isoscope::Shape::from_parts(
        shape.name.clone(),
        (*shape.mesh).clone(),
        (*shape.topology).clone(),
    )
}

/// The intrinsic symmetry map of a shape (what `isoscope symmetry` computes by default).
pub fn symmetry(shape: &ShapeInput, progress: &Progress, tx: &Sender<Outcome>) -> Result<()> {
    let options = SymmetryOptions::for_symmetry();
    // Above the size the pipeline works on a decimation and lifts the map (`isoscope::multires`):
    // the shape's own matrix is neither needed nor computed.
    let p = if options.multiresolution.decimates(shape.mesh.vertex_count()) {
        bare_shape(shape)
    } else {
        let (d, s) = analyse(shape, progress, tx)?;
        pipeline_shape(shape, d, s)?
    };
    progress.check()?;
    progress.stage("symmetry map", 0);
    let map = isoscope::symmetry(&p, SPECTRUM_K, options, progress).map_err(lifted)?;
    let _ = tx.send(Outcome::Symmetry {
        shape: shape.index,
        map: Arc::new(map),
    });
    Ok(())
}

/// The correspondence X → Y (what `isoscope correspond` computes by default) and its stable
/// regions (the defaults of `isoscope stable`: ε from Y's spectrum, local distortion on rings
/// of 0.1 √area(X)).
pub fn correspondence(
    x: &ShapeInput,
    y: &ShapeInput,
    progress: &Progress,
    tx: &Sender<Outcome>,
) -> Result<()> {
    let options = CorrespondenceOptions::default();
    let mr = options.multiresolution;
    // Above the size, on decimations lifted to every vertex (`isoscope::multires`), without the
    // shapes' own matrices.
    let (px, py) = if mr.decimates(x.mesh.vertex_count()) || mr.decimates(y.mesh.vertex_count()) {
        (bare_shape(x), bare_shape(y))
    } else {
        let (dx, sx) = analyse(x, progress, tx)?;
        let (dy, sy) = analyse(y, progress, tx)?;
        (pipeline_shape(x, dx, sx)?, pipeline_shape(y, dy, sy)?)
    };
    progress.check()?;
    progress.stage("correspondence", 0);
    let (result, multires) =
        isoscope::correspond_detailed(&px, &py, SPECTRUM_K, options, progress).map_err(lifted)?;
    let stable = match &multires {
        Some(info) => isoscope::multires::stable(&px, &py, &result, info, SPECTRUM_K, progress),
        None => isoscope::stable(&px, &py, &result, SPECTRUM_K, None, progress),
    }
    .map_err(lifted)?;
    let _ = tx.send(Outcome::Correspondence {
        result: Arc::new(result),
        stable: Arc::new(stable),
    });
    Ok(())
}
