//! Analyses of shapes above a size ([`MultiresolutionOptions::above`]) on decimations of them,
//! lifted to every vertex of the meshes (`isoscope_analysis::lift`): memory O(m·n) for m anchor
//! rows instead of the n² distance matrix, so a 50k-vertex pair runs where its two matrices
//! (2 × 10 GiB) would not fit.
//!
//! Each shape is decimated on its own (the two meshes share nothing) to
//! [`MultiresolutionOptions::vertices`]; the analysis runs there as it would on any mesh of that
//! size (its distances, spectra, orientation repair); the coarse map is carried up through each
//! vertex's nearest decimation vertex and refined at full resolution by fast-marching rows from
//! anchors and their images.

use std::sync::Arc;
use std::time::Instant;

use isoscope_analysis::distance_refine::farthest_points;
use isoscope_analysis::neighbourhood::{nearest_seed, nearest_vertices};
use isoscope_analysis::{
    Control, Correspondence, CorrespondenceOptions, LiftOptions, MultiresolutionOptions, Stages,
    SymmetryMap, SymmetryOptions, refine_by_rows,
};
use isoscope_geodesic::{FimOptions, FimSolver};

use crate::error::{Error, Result};
use crate::shape::Shape;

/// A shape's decimation and how its vertices relate to the mesh's.
#[derive(Debug)]
pub struct Coarse {
    /// The decimated shape (its own distances and spectrum, computed on first need).
    pub shape: Shape,
    /// For each decimation vertex, the mesh vertex it is (increasing).
    pub kept: Vec<u32>,
    /// For each mesh vertex, the decimation vertex nearest it by edge paths.
    pub label: Vec<u32>,
    /// The vertex count asked for.
    pub target: usize,
}

impl Coarse {
    /// The decimation of `shape` to about `vertices` vertices.
    pub fn of(shape: &Shape, vertices: usize) -> Result<Coarse> {
        let d = isoscope_mesh::decimate(&shape.mesh, vertices)?;
        let label = nearest_seed(&shape.mesh, &shape.topology, &d.kept);
        let n = d.mesh.vertex_count();
        Ok(Coarse {
            shape: Shape::from_mesh(format!("{} (decimated to {n})", shape.name), d.mesh),
            kept: d.kept,
            label,
            target: vertices,
        })
    }
}

/// One side of an analysis: the shape itself, or its decimation.
enum Side<'a> {
    Itself(&'a Shape),
    Decimated(Arc<Coarse>),
}

impl<'a> Side<'a> {
    fn of(shape: &'a Shape, options: &MultiresolutionOptions) -> Result<Side<'a>> {
        Ok(if options.decimates(shape.vertex_count()) {
            Side::Decimated(shape.coarse(options.vertices)?)
        } else {
            Side::Itself(shape)
        })
    }

    /// The shape the analysis runs on.
    fn shape(&self) -> &Shape {
        match self {
            Side::Itself(s) => s,
            Side::Decimated(c) => &c.shape,
        }
    }

    /// The mesh vertex of analysis vertex `v`.
    fn up(&self, v: u32) -> u32 {
        match self {
            Side::Itself(_) => v,
            Side::Decimated(c) => c.kept[v as usize],
        }
    }

    /// The analysis vertex standing for mesh vertex `p`.
    fn down(&self, p: usize) -> usize {
        match self {
            Side::Itself(_) => p,
            Side::Decimated(c) => c.label[p] as usize,
        }
    }
}

/// What a multi-resolution analysis did besides its full-resolution result.
#[derive(Debug, Clone, PartialEq)]
pub struct Multiresolution {
    /// Vertices of the shapes the analysis ran on (X's and Y's; the same shape twice for a
    /// symmetry map).
    pub analysed_vertices: (usize, usize),
    /// The analysis's map carried up to every vertex before the refinement at full resolution:
    /// what the decimations alone give.
    pub carried: Vec<u32>,
    /// Vertices moved by each round of each pass of the refinement.
    pub moved: Vec<Vec<usize>>,
    /// Wall time of each step: the decimation, the analysis on it, the anchor rows, the lift.
    pub stages: Stages,
    /// The analysis's own map, between the shapes it ran on.
    pub coarse_map: Vec<u32>,
    /// The options it ran with (which shapes were decimated, and to what size).
    pub options: MultiresolutionOptions,
}

/// Fast-marching rows from `sources` on the solver's mesh (m × n, row-major), in parallel over
/// sources, in blocks with a cancel check between them.
fn rows(solver: &FimSolver, sources: &[u32], control: &dyn Control) -> Result<Vec<f32>> {
    let n = solver.vertex_count();
    let mut out = Vec::new();
    out.try_reserve_exact(sources.len() * n).map_err(|_| {
        Error::Invalid(format!(
            "cannot allocate {} anchor rows of {n} vertices",
            sources.len()
        ))
    })?;
    out.resize(sources.len() * n, 0.0f32);
    control.steps(sources.len() as u64);
    const BLOCK: usize = 64;
    for (chunk, block) in sources.chunks(BLOCK).zip(out.chunks_mut(BLOCK * n)) {
        control.check()?;
        solver.marching_rows_into(chunk, block, &|k| control.advance(k as u64));
    }
    Ok(out)
}

/// Anchors of a lift: farthest points of the analysed shape of `side` (its distances are held),
/// as its own vertex ids.
fn anchors(side: &Side<'_>, options: &LiftOptions, control: &dyn Control) -> Result<Vec<u32>> {
    let s = side.shape();
    let d = s.distances(control)?.as_slice();
    Ok(farthest_points(d, s.vertex_count(), options.anchors.max(1))
        .into_iter()
        .map(|a| a as u32)
        .collect())
}

/// The lift (module doc of `isoscope_analysis::lift`): `coarse_map` (analysis vertices of `x`
/// → analysis vertices of `y`) carried up and refined on the full meshes.
fn lift(
    (x, sx): (&Shape, &Side<'_>),
    (y, sy): (&Shape, &Side<'_>),
    coarse_map: &[u32],
    multiresolution: &MultiresolutionOptions,
    mut stages: Stages,
    control: &dyn Control,
) -> Result<(Vec<u32>, f64, Multiresolution)> {
    let options = &multiresolution.lift;
    let carried: Vec<u32> = (0..x.vertex_count())
        .map(|p| sy.up(coarse_map[sx.down(p)]))
        .collect();
    let coarse_anchors = anchors(sx, options, control)?;
    let ax: Vec<u32> = coarse_anchors.iter().map(|&a| sx.up(a)).collect();
    let mut images: Vec<u32> = coarse_anchors
        .iter()
        .map(|&a| sy.up(coarse_map[a as usize]))
        .collect();
    let (nx, ny) = (x.vertex_count(), y.vertex_count());
    let t = Instant::now();
    control.stage("anchor rows");
    let solver_x = FimSolver::new(&x.mesh, &x.topology, FimOptions::default());
    let same = std::ptr::eq(x, y);
    let solver_y = (!same).then(|| FimSolver::new(&y.mesh, &y.topology, FimOptions::default()));
    let solver_y = solver_y.as_ref().unwrap_or(&solver_x);
    let x_rows = rows(&solver_x, &ax, control)?;
    stages
        .entries
        .push(("anchor rows".into(), t.elapsed().as_secs_f64()));
    let around = stages.time("candidate lists", || {
        nearest_vertices(&y.mesh, &y.topology, options.candidates.max(1))
    });
    let mut map = carried.clone();
    let mut distortion = f64::NAN;
    let mut moved = Vec::new();
    for pass in 0..options.passes.max(1) {
        let t = Instant::now();
        control.stage("anchor rows");
        let y_rows = rows(solver_y, &images, control)?;
        stages
            .entries
            .push(("anchor rows".into(), t.elapsed().as_secs_f64()));
        control.check()?;
        control.stage("lift");
        let lifted = stages.time("lift", || {
            refine_by_rows((&x_rows, nx), (y_rows, ny), &around, map, options)
        })?;
        tracing::debug!(pass, moved = ?lifted.moved, distortion = lifted.distortion, "lift pass");
        map = lifted.map;
        distortion = lifted.distortion;
        moved.push(lifted.moved);
        let next: Vec<u32> = ax.iter().map(|&a| map[a as usize]).collect();
        if next == images {
            break;
        }
        images = next;
    }
    let info = Multiresolution {
        analysed_vertices: (sx.shape().vertex_count(), sy.shape().vertex_count()),
        carried,
        moved,
        stages,
        coarse_map: coarse_map.to_vec(),
        options: *multiresolution,
    };
    Ok((map, distortion, info))
}

/// Whether a correspondence X → Y runs on decimations.
pub fn decimates_pair(x: &Shape, y: &Shape, options: &MultiresolutionOptions) -> bool {
    options.decimates(x.vertex_count()) || options.decimates(y.vertex_count())
}

/// The correspondence X → Y on decimations of the shapes above the size, lifted to every vertex
/// of X: the full-resolution map (its stability field carried up from the decimation's) and what
/// the lift did.
pub fn correspond(
    x: &Shape,
    y: &Shape,
    k: usize,
    options: CorrespondenceOptions,
    control: &dyn Control,
) -> Result<(Correspondence, Multiresolution)> {
    let mr = options.multiresolution;
    crate::budget::check_multires("the correspondence", &[x, y], &mr)?;
    let mut stages = Stages::default();
    let (sx, sy) = stages.time("decimation", || {
        Ok::<_, Error>((Side::of(x, &mr)?, Side::of(y, &mr)?))
    })?;
    for (side, name) in [(&sx, "x"), (&sy, "y")] {
        let s = side.shape();
        stages.time(&format!("distances {name}"), || {
            s.distances(control).map(|_| ())
        })?;
        stages.time(&format!("spectrum {name}"), || {
            s.spectrum(k, control).map(|_| ())
        })?;
    }
    let coarse = crate::analyses::correspond_direct(sx.shape(), sy.shape(), k, options, control)?;
    stages.entries.extend(coarse.stages.entries.iter().cloned());
    let (map, distortion, info) = lift((x, &sx), (y, &sy), &coarse.map, &mr, stages, control)?;
    let stability = (0..x.vertex_count())
        .map(|p| coarse.stability[sx.down(p)])
        .collect();
    Ok((
        Correspondence {
            map,
            signs: coarse.signs,
            distortion,
            c_xy: coarse.c_xy,
            stability,
            mirrored_patches: coarse.mirrored_patches,
            stages: info.stages.clone(),
        },
        info,
    ))
}

/// The symmetry map of a shape above the size, found on its decimation and lifted to every
/// vertex (the symmetry measure and ε carried up from the decimation's).
pub fn symmetry(
    shape: &Shape,
    k: usize,
    options: SymmetryOptions,
    control: &dyn Control,
) -> Result<(SymmetryMap, Multiresolution)> {
    let mr = options.multiresolution;
    crate::budget::check_multires("the symmetry map", &[shape], &mr)?;
    let mut stages = Stages::default();
    let side = stages.time("decimation", || Side::of(shape, &mr))?;
    let s = side.shape();
    stages.time("distances", || s.distances(control).map(|_| ()))?;
    stages.time("spectrum", || s.spectrum(k, control).map(|_| ()))?;
    let coarse = stages.time("symmetry of the decimation", || {
        crate::analyses::symmetry_direct(side.shape(), k, options, control)
    })?;
    let (map, distortion, info) = lift(
        (shape, &side),
        (shape, &side),
        &coarse.map,
        &mr,
        stages,
        control,
    )?;
    let measure = (0..shape.vertex_count())
        .map(|p| coarse.measure[side.down(p)])
        .collect();
    Ok((
        SymmetryMap {
            map,
            signs: coarse.signs,
            asymmetry: coarse.asymmetry,
            distortion,
            measure,
            epsilon: coarse.epsilon,
        },
        info,
    ))
}

/// The stable regions of a multi-resolution correspondence `c` (X → Y, `info` from
/// [`correspond`]): computed on the decimations with their map (the defaults of
/// [`crate::stable`]), then carried up — each vertex takes the local distortion of the
/// decimation vertex standing for it; the mask is its own (carried-up) stability against ε.
pub fn stable(
    x: &Shape,
    y: &Shape,
    c: &Correspondence,
    info: &Multiresolution,
    k: usize,
    control: &dyn Control,
) -> Result<isoscope_analysis::StableRegions> {
    let (sx, sy) = (Side::of(x, &info.options)?, Side::of(y, &info.options)?);
    let ncx = sx.shape().vertex_count();
    if c.map.len() != x.vertex_count() || info.coarse_map.len() != ncx {
        return Err(Error::Invalid(format!(
            "a lifted map of {} vertices (analysed on {}) for X of {} ({ncx} analysed)",
            c.map.len(),
            info.coarse_map.len(),
            x.vertex_count()
        )));
    }
    let coarse = Correspondence {
        map: info.coarse_map.clone(),
        stability: (0..ncx as u32)
            .map(|v| c.stability[sx.up(v) as usize])
            .collect(),
        stages: Stages::default(),
        ..c.clone()
    };
    let st = crate::analyses::stable(sx.shape(), sy.shape(), &coarse, k, None, control)?;
    let mask: Vec<bool> = c.stability.iter().map(|&s| s <= st.epsilon).collect();
    let sum = c
        .stability
        .iter()
        .zip(&mask)
        .filter(|(_, m)| **m)
        .map(|(s, _)| s)
        .sum();
    let share = mask.iter().filter(|&&m| m).count() as f64 / mask.len().max(1) as f64;
    Ok(isoscope_analysis::StableRegions {
        epsilon: st.epsilon,
        local_distortion: (0..x.vertex_count())
            .map(|p| st.local_distortion[sx.down(p)])
            .collect(),
        mask,
        sum,
        share,
    })
}
