//! The analyses on [`Shape`]s, each computing the distances and spectra it needs on first use:
//! the symmetry map, the correspondence, its stable regions (and their validation against a
//! truth) and the evaluation of a map.

use isoscope_analysis::{
    Control, Correspondence, CorrespondenceOptions, MapError, StableOptions, StableRegions,
    StableValidation, SymmetryMap, SymmetryOptions, correspond_with, map_error_at, stable_regions,
    symmetry_map_with,
};

use crate::error::{Error, Result};
use crate::shape::Shape;

/// The intrinsic self-symmetry map of `shape` from `k` eigenpairs of its D_g.
pub fn symmetry(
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

/// The correspondence X → Y from `k` eigenpairs of each shape's D_g, with no prior map.
pub fn correspond(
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
    let sx = x.spectrum(k, control)?;
    let sy = y.spectrum(k, control)?;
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
    crate::budget::check_analysis("the stable regions", &[x, y])?;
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

/// The geodesic errors of `map` (X → Y) against `truth`, measured on Y's distances (÷ √area Y):
/// with flips counted, and with flips forgiven where `truth.flipped` is given.
pub fn evaluate(
    y: &Shape,
    map: &[u32],
    truth: &Truth,
    control: &dyn Control,
) -> Result<Evaluation> {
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
