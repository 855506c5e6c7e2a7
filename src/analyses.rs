//! The analyses on [`Shape`]s, each computing the distances and spectra it needs on first use:
//! the symmetry map, the correspondence, its stable regions (and their validation against a
//! truth) and the evaluation of a map.

use std::sync::Arc;

use isoscope_analysis::{
    CancelOnly, Control, Correspondence, CorrespondenceOptions, MapError, StableOptions,
    StableRegions, StableValidation, SymmetryMap, SymmetryOptions, correspond_with, map_error_at,
    stable_regions, summarise_errors, symmetry_map_with,
};

use isoscope_spectral::Spectrum;

use crate::error::{Error, Result};
use crate::multires::Multiresolution;
use crate::shape::Shape;

/// The intrinsic self-symmetry map of `shape` from `k` eigenpairs of its D_g; above
/// `options.multiresolution.above` vertices, found on a decimation and lifted to every vertex
/// ([`crate::multires`]).
pub fn symmetry(
    shape: &Shape,
    k: usize,
    options: SymmetryOptions,
    control: &dyn Control,
) -> Result<SymmetryMap> {
    if options.multiresolution.decimates(shape.vertex_count()) {
        return Ok(crate::multires::symmetry(shape, k, options, control)?.0);
    }
    symmetry_direct(shape, k, options, control)
}

/// [`symmetry`] on the shape as it is, whatever its size.
pub(crate) fn symmetry_direct(
    shape: &Shape,
    k: usize,
    options: SymmetryOptions,
    control: &dyn Control,
) -> Result<SymmetryMap> {
    crate::budget::check_analysis("the symmetry map", &[shape])?;
    let spectrum = shape.spectrum(k, control)?;
    let d = shape.distances(control)?.as_slice();
    control.check()?;
    Ok(symmetry_map_with(
        d,
        &spectrum,
        Some(&shape.mesh),
        options,
        control,
    )?)
}

/// The correspondence X → Y from `k` eigenpairs of each shape's D_g, with no prior map; where
/// either shape has more than `options.multiresolution.above` vertices, found on decimations and
/// lifted to every vertex ([`crate::multires`]).
pub fn correspond(
    x: &Shape,
    y: &Shape,
    k: usize,
    options: CorrespondenceOptions,
    control: &dyn Control,
) -> Result<Correspondence> {
    Ok(correspond_detailed(x, y, k, options, control)?.0)
}

/// [`correspond`], with what the multi-resolution path did where it ran.
pub fn correspond_detailed(
    x: &Shape,
    y: &Shape,
    k: usize,
    options: CorrespondenceOptions,
    control: &dyn Control,
) -> Result<(Correspondence, Option<Multiresolution>)> {
    if crate::multires::decimates_pair(x, y, &options.multiresolution) {
        let (c, m) = crate::multires::correspond(x, y, k, options, control)?;
        return Ok((c, Some(m)));
    }
    Ok((correspond_direct(x, y, k, options, control)?, None))
}

/// [`correspond`] on the shapes as they are, whatever their size.
pub(crate) fn correspond_direct(
    x: &Shape,
    y: &Shape,
    k: usize,
    options: CorrespondenceOptions,
    control: &dyn Control,
) -> Result<Correspondence> {
    if options.k0 == 0 || options.k0 > k {
        return Err(Error::Invalid(format!(
            "k0 = {}: between 1 and k = {k}",
            options.k0
        )));
    }
    crate::budget::check_analysis("the correspondence", &[x, y])?;
    // Each shape's distances, spectrum and (for ZoomOut) Laplace–Beltrami basis, the two shapes
    // side by side; Y's progress goes unreported beside X's. The basis needs no distances: it
    // is computed first, beside them, so that its sequential parts overlap their parallel work.
    let prepare = |s: &Shape, control: &dyn Control| -> Result<Arc<Spectrum>> {
        let basis = || {
            if options.zoomout.enabled() && control.check().is_ok() {
                s.prefetch_laplace_basis(options.zoomout.basis_size(s.vertex_count()));
            }
        };
        rayon::join(basis, || s.spectrum(k, control)).1
    };
    let (sx, sy) = rayon::join(|| prepare(x, control), || prepare(y, &CancelOnly(control)));
    let (sx, sy) = (sx?, sy?);
    control.check()?;
    let (ax, ay) = (x.as_analysed(&sx, control)?, y.as_analysed(&sy, control)?);
    Ok(correspond_with(ax, ay, options, control)?)
}

/// The stable regions of a correspondence X → Y (`options`: None for the defaults of the shapes'
/// areas, as `isoscope stable` uses).
pub fn stable(
    x: &Shape,
    y: &Shape,
    c: &Correspondence,
    k: usize,
    options: Option<StableOptions>,
    control: &dyn Control,
) -> Result<StableRegions> {
    let nx = x.vertex_count();
    if c.map.len() != nx || c.stability.len() != nx {
        return Err(Error::Invalid(format!(
            "a map of {} vertices (stability {}) for X of {nx}",
            c.map.len(),
            c.stability.len()
        )));
    }
    // No multi-resolution path for stable regions: the refusal advises decimating only.
    crate::budget::check_analysis_advising("the stable regions", &[x, y], false)?;
    let sy = y.spectrum(k, control)?;
    let options = options.unwrap_or_else(|| StableOptions::for_areas(x.area(), y.area()));
    let (dx, dy) = (x.distances(control)?, y.distances(control)?);
    Ok(stable_regions(
        dx.as_slice(),
        dy.as_slice(),
        &sy,
        &c.map,
        &c.stability,
        options,
    ))
}

/// Ground truth of a map X → Y: source vertices of X, their true images on Y and, to forgive a
/// left/right flip, their mirrored images.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Truth {
    /// Vertices of X where the map is judged.
    pub points: Vec<u32>,
    /// Their true images on Y.
    pub targets: Vec<u32>,
    /// The images under Y's symmetry (None: flips cannot be forgiven).
    pub flipped: Option<Vec<u32>>,
}

impl Truth {
    /// The same numbering on both shapes: every vertex maps to itself; `flip` is Y's symmetry as
    /// a partner per vertex.
    pub fn identity(n: usize, flip: Option<Vec<u32>>) -> Truth {
        let points: Vec<u32> = (0..n as u32).collect();
        Truth {
            targets: points.clone(),
            points,
            flipped: flip,
        }
    }
}

/// Truth points at most in an evaluation by distance rows ([`evaluate`] on a shape whose matrix is
/// not held and above [`DIRECT_EVALUATION_LIMIT`] vertices): evenly spaced in the truth's list.
pub const EVALUATION_POINTS: usize = 2000;

/// Vertices of Y up to which [`evaluate`] computes Y's whole matrix when it is not held; above,
/// it marches from the truth's points only.
pub const DIRECT_EVALUATION_LIMIT: usize = 6000;

/// The geodesic errors of `map` (X → Y) against `truth`, measured on Y's distances (÷ √area Y):
/// with flips counted, and with flips forgiven where `truth.flipped` is given. Y's matrix is used
/// where held (or computed up to [`DIRECT_EVALUATION_LIMIT`] vertices); above, distances come
/// from fast-marching rows of at most [`EVALUATION_POINTS`] truth points ([`evaluate_by_rows`]).
pub fn evaluate(
    y: &Shape,
    map: &[u32],
    truth: &Truth,
    control: &dyn Control,
) -> Result<Evaluation> {
    if y.distances_if_known().is_none() && y.vertex_count() > DIRECT_EVALUATION_LIMIT {
        return Ok(
            evaluate_by_rows(y, &[map], truth, EVALUATION_POINTS, control)?
                .pop()
                .expect("one map"),
        );
    }
    let d = y.distances(control)?.as_slice();
    let (n, area) = (y.vertex_count(), y.area());
    let counted = map_error_at(d, n, area, map, &truth.points, &truth.targets, None)?;
    let forgiven = match &truth.flipped {
        Some(f) => Some(map_error_at(
            d,
            n,
            area,
            map,
            &truth.points,
            &truth.targets,
            Some(f),
        )?),
        None => None,
    };
    Ok(Evaluation { counted, forgiven })
}

/// The errors of each of `maps` (X → Y) against `truth` at up to `points` of its points (evenly
/// spaced in its list; 0: all), from one fast march on Y per distinct true (and flipped) image:
/// O(rows × n) memory in blocks, never Y's matrix.
pub fn evaluate_by_rows(
    y: &Shape,
    maps: &[&[u32]],
    truth: &Truth,
    points: usize,
    control: &dyn Control,
) -> Result<Vec<Evaluation>> {
    let ny = y.vertex_count();
    let total = truth.points.len();
    if truth.targets.len() != total || truth.flipped.as_ref().is_some_and(|f| f.len() != total) {
        return Err(Error::Invalid(format!(
            "a truth of {total} points with {} targets",
            truth.targets.len()
        )));
    }
    for map in maps {
        isoscope_analysis::check_ids("the map", map, ny)?;
        isoscope_analysis::check_ids("the points", &truth.points, map.len())?;
    }
    isoscope_analysis::check_ids("the truth", &truth.targets, ny)?;
    if let Some(f) = &truth.flipped {
        isoscope_analysis::check_ids("the flipped truth", f, ny)?;
    }
    let stride = if points == 0 {
        1
    } else {
        total.div_ceil(points).max(1)
    };
    let chosen: Vec<usize> = (0..total).step_by(stride).collect();
    // The sources: every chosen point's true image and flipped image.
    let mut sources: Vec<u32> = chosen.iter().map(|&j| truth.targets[j]).collect();
    if let Some(f) = &truth.flipped {
        sources.extend(chosen.iter().map(|&j| f[j]));
    }
    sources.sort_unstable();
    sources.dedup();
    let solver = isoscope_geodesic::FimSolver::new(
        &y.mesh,
        &y.topology,
        isoscope_geodesic::FimOptions::default(),
    );
    let scale = y.area().sqrt();
    // errors[m][0 | 1][j]: map m's error at chosen point j against the truth / the flipped truth.
    let mut errors = vec![[vec![0.0f64; chosen.len()], vec![0.0f64; chosen.len()]]; maps.len()];
    let row_of = |v: u32| sources.binary_search(&v).expect("a source");
    // For each source, the (point, which truth) entries it serves.
    let mut serves: Vec<Vec<(usize, usize)>> = vec![Vec::new(); sources.len()];
    for (j, &c) in chosen.iter().enumerate() {
        serves[row_of(truth.targets[c])].push((j, 0));
        if let Some(f) = &truth.flipped {
            serves[row_of(f[c])].push((j, 1));
        }
    }
    control.stage("evaluation rows");
    control.steps(sources.len() as u64);
    const BLOCK: usize = 64;
    let mut buf = vec![0.0f32; BLOCK.min(sources.len()) * ny];
    for (b, chunk) in sources.chunks(BLOCK).enumerate() {
        control.check()?;
        let out = &mut buf[..chunk.len() * ny];
        solver.marching_rows_into(chunk, out, &|k| control.advance(k as u64));
        for (r, row) in out.chunks_exact(ny).enumerate() {
            for &(j, which) in &serves[b * BLOCK + r] {
                let p = truth.points[chosen[j]] as usize;
                for (m, map) in maps.iter().enumerate() {
                    errors[m][which][j] = row[map[p] as usize] as f64 / scale;
                }
            }
        }
    }
    Ok(errors
        .into_iter()
        .map(|[direct, flipped]| Evaluation {
            counted: summarise_errors(direct.clone(), None),
            forgiven: truth
                .flipped
                .as_ref()
                .map(|_| summarise_errors(direct, Some(flipped))),
        })
        .collect())
}

/// A map's errors with flips counted and, where the symmetric truth is known, forgiven.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Against the truth as given.
    pub counted: MapError,
    /// Against the better of the truth and its mirror image (None without the mirror).
    pub forgiven: Option<MapError>,
}

/// How well the stable regions of `c` (X → Y) find where the true map keeps local geodesics:
/// the truth's points of X and their true images, against the stability field and `stable`.
pub fn validate_stable(
    x: &Shape,
    y: &Shape,
    c: &Correspondence,
    stable: &StableRegions,
    truth: &Truth,
    control: &dyn Control,
) -> Result<StableValidation> {
    let (dx, dy) = (x.distances(control)?, y.distances(control)?);
    Ok(isoscope_analysis::validate_stable(
        dx.as_slice(),
        dy.as_slice(),
        (x.vertex_count(), y.vertex_count()),
        (&truth.points, &truth.targets),
        (&c.stability, stable),
        (x.area(), y.area()),
    )?)
}
