//! Stable regions of two poses under a map π: X → Y (the paper's eq. stable), a local
//! distortion field from the distance matrices, and their validation against a true map.
//!
//! ε, the threshold of S_XY, comes from Y's own spectrum ([`displacement_epsilon`]): the
//! spectral mismatch that moving a vertex's image by `radius` on Y would cause. A vertex of X is
//! stable when its mismatch under the map is no larger: the two poses agree there as closely as
//! a map accurate to `radius` can show.

use isoscope_spectral::Spectrum;
use rayon::prelude::*;

use crate::error::{AnalysisError, check_ids};
use crate::evaluate::roc_auc;

/// Default scale of the stable regions as a fraction of √area(X): the local distortion's
/// neighbourhood and the displacement that sets ε (a tenth of the shape's size, about a limb's
/// width on a body: smaller rings on a 5k mesh hold too few vertices for a stable mean).
pub const STABLE_RADIUS: f64 = 0.1;

/// Settings of [`stable_regions`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StableOptions {
    /// ε of S_XY (None: [`displacement_epsilon`] of Y at `radius`).
    pub epsilon: Option<f64>,
    /// Scale, in the distance matrices' units: the local distortion compares distances between
    /// radius/2 and radius; ε is the mismatch of a displacement by radius.
    pub radius: f64,
    /// Eigenvectors of the stability field ([`crate::Correspondence::stability`]: the search's
    /// k0).
    pub k0: usize,
    /// √(area X / area Y): Y's distances times this are on X's scale (the local distortion
    /// measures the stretch of an isometry up to scale, as the correspondence finds it).
    pub y_to_x: f64,
}

impl StableOptions {
    /// The defaults for shapes X and Y of these surface areas: radius [`STABLE_RADIUS`]·√area X,
    /// ε from Y, k0 as the correspondence's.
    pub fn for_areas(area_x: f64, area_y: f64) -> Self {
        StableOptions {
            epsilon: None,
            radius: STABLE_RADIUS * area_x.sqrt(),
            k0: crate::SearchOptions::default().k0,
            y_to_x: (area_x / area_y).sqrt(),
        }
    }
}

/// Stable-region measures.
#[derive(Debug, Clone, PartialEq)]
pub struct StableRegions {
    /// The threshold ε used for the mask.
    pub epsilon: f64,
    /// S_XY: whether each vertex of X is stable (spectral stability ≤ ε).
    pub mask: Vec<bool>,
    /// S̄_XY = Σ_{p∈S} stability(p).
    pub sum: f64,
    /// Share of X's vertices in S_XY.
    pub share: f64,
    /// Per vertex of X: [`local_distortion`] under the map — how much the neighbourhood of p is
    /// stretched (0 where X and Y agree isometrically, whatever the bending).
    pub local_distortion: Vec<f64>,
}

/// The stable regions of X under `map` (into Y, whose distances are `dy` and spectrum `y`), from
/// the spectral `stability` field ([`crate::Correspondence::stability`]) thresholded at ε, and
/// the local distortion at `options.radius`.
pub fn stable_regions(
    dx: &[f32],
    dy: &[f32],
    y: &Spectrum,
    map: &[u32],
    stability: &[f64],
    options: StableOptions,
) -> StableRegions {
    let nx = map.len();
    assert_eq!(stability.len(), nx, "a stability value per vertex of X");
    assert_eq!(dx.len(), nx * nx, "X's distance matrix and map disagree");
    let epsilon = options.epsilon.unwrap_or_else(|| {
        displacement_epsilon(dy, y, options.k0, options.radius / options.y_to_x)
    });
    let mask: Vec<bool> = stability.iter().map(|&s| s <= epsilon).collect();
    let sum = stability
        .iter()
        .zip(&mask)
        .filter(|&(_, &m)| m)
        .map(|(s, _)| s)
        .sum::<f64>()
        + 0.0; // an empty sum is −0
    let share = mask.iter().filter(|&&m| m).count() as f64 / nx.max(1) as f64;
    let matched: Vec<(u32, u32)> = (0..nx as u32).zip(map.iter().copied()).collect();
    let local_distortion = local_distortion(
        (dx, nx),
        (dy, y.n, options.y_to_x),
        &matched,
        options.radius,
    );
    StableRegions {
        epsilon,
        mask,
        sum,
        share,
        local_distortion,
    }
}

/// Vertices of Y sampled for [`displacement_epsilon`].
const EPSILON_SAMPLES: usize = 1000;

/// ε from Y alone: the median over sampled vertices y of the mean |Φ̄_Y(y) − Φ̄_Y(q)|₂ (first
/// `k0` eigenvectors, scaled to unit mean square as the stability field is) over the vertices q
/// at geodesic distance `radius` ± 25 % — the mismatch that a displacement of y's image by
/// `radius` would cause.
pub fn displacement_epsilon(dy: &[f32], y: &Spectrum, k0: usize, radius: f64) -> f64 {
    let (n, k) = (y.n, k0.min(y.k()).max(1));
    assert_eq!(dy.len(), n * n, "Y's distance matrix and spectrum disagree");
    let scale = (n as f64).sqrt();
    let (lo, hi) = (0.75 * radius, 1.25 * radius);
    let step = n.div_ceil(EPSILON_SAMPLES).max(1);
    let mut means: Vec<f64> = (0..n)
        .into_par_iter()
        .step_by(step)
        .filter_map(|v| {
            let row = &dy[v * n..(v + 1) * n];
            let (mut acc, mut count) = (0.0f64, 0usize);
            for (q, &d) in row.iter().enumerate() {
                let d = d as f64;
                if d >= lo && d <= hi {
                    let sq: f64 = (0..k)
                        .map(|j| {
                            let e = y.vector(j);
                            let diff = (e[v] - e[q]) * scale;
                            diff * diff
                        })
                        .sum();
                    acc += sq.sqrt();
                    count += 1;
                }
            }
            (count > 0).then(|| acc / count as f64)
        })
        .collect();
    if means.is_empty() {
        return 0.0;
    }
    means.sort_by(f64::total_cmp);
    means[means.len() / 2]
}

/// Per matched pair (p, π(p)): the mean |D_X(p,q) − s·D_Y(π(p),π(q))| / D_X(p,q) over the other
/// matched q with radius/2 ≤ D_X(p,q) ≤ radius (0 where there are none), s = `y_to_x` bringing
/// Y to X's scale. A ring rather than a ball: the nearest neighbours' relative errors are
/// dominated by where a vertex sits within its triangle, not by the stretch of the surface.
pub fn local_distortion(
    (dx, nx): (&[f32], usize),
    (dy, ny, y_to_x): (&[f32], usize, f64),
    matched: &[(u32, u32)],
    radius: f64,
) -> Vec<f64> {
    matched
        .par_iter()
        .map(|&(p, pi)| {
            let row = &dx[p as usize * nx..(p as usize + 1) * nx];
            let image = &dy[pi as usize * ny..(pi as usize + 1) * ny];
            let (mut acc, mut count) = (0.0f64, 0usize);
            for &(q, qi) in matched {
                let d = row[q as usize] as f64;
                if d >= 0.5 * radius && d <= radius {
                    acc += (d - y_to_x * image[qi as usize] as f64).abs() / d;
                    count += 1;
                }
            }
            if count == 0 { 0.0 } else { acc / count as f64 }
        })
        .collect()
}

/// Truth for [`validate`]: the scale and threshold at which a vertex counts as distorted.
pub const TRUTH_RADIUS: f64 = 0.1;
/// A vertex whose true map changes the distances of its ring at [`TRUTH_RADIUS`] by more than
/// this (relative, mean) counts as distorted. BCICP's listed points carry their own error (each
/// template point on the nearest vertex of a remesh): near-isometric pairs (FAUST one person)
/// have a median of 0.07–0.12 under the truth, so a threshold below that would label noise.
pub const TRUTH_THRESHOLD: f64 = 0.15;

/// How well a stability field finds the vertices the true map keeps undistorted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StableValidation {
    /// Share of the listed vertices that the true map distorts (its local distortion above
    /// [`TRUTH_THRESHOLD`]).
    pub distorted: f64,
    /// ROC AUC of the spectral stability field as a detector of the distorted vertices (1:
    /// every distorted vertex less stable than every undistorted one; 0.5: chance). None where
    /// either class is empty.
    pub auc_stability: Option<f64>,
    /// The same for the local distortion under the map found.
    pub auc_local_distortion: Option<f64>,
    /// Share of the vertices flagged stable (S_XY) that the truth keeps undistorted.
    pub precision: Option<f64>,
    /// Share of the undistorted vertices that are flagged stable.
    pub recall: Option<f64>,
}

/// Validation of `stable` (found under some map) against the true map at the listed `points` of
/// X and their true images `truth` in Y (the first listing of a vertex counts); `areas` are the
/// two shapes' surface areas. Inputs whose sizes disagree or ids out of range are errors.
pub fn validate(
    dx: &[f32],
    dy: &[f32],
    (nx, ny): (usize, usize),
    (points, truth): (&[u32], &[u32]),
    (stability, stable): (&[f64], &StableRegions),
    areas: (f64, f64),
) -> Result<StableValidation, AnalysisError> {
    if dx.len() != nx * nx || dy.len() != ny * ny {
        return Err(AnalysisError::Input(format!(
            "{} and {} distances for shapes of {nx} and {ny} vertices",
            dx.len(),
            dy.len()
        )));
    }
    if points.len() != truth.len() {
        return Err(AnalysisError::Input(format!(
            "{} ground-truth points with {} images",
            points.len(),
            truth.len()
        )));
    }
    check_ids("ground-truth points", points, nx)?;
    check_ids("ground-truth images", truth, ny)?;
    if stability.len() != nx || stable.mask.len() != nx || stable.local_distortion.len() != nx {
        return Err(AnalysisError::Input(format!(
            "a stability field of {} and stable regions of {} vertices for X of {nx}",
            stability.len(),
            stable.mask.len()
        )));
    }
    let mut seen = vec![false; nx];
    let matched: Vec<(u32, u32)> = points
        .iter()
        .zip(truth)
        .filter(|(p, _)| !std::mem::replace(&mut seen[**p as usize], true))
        .map(|(&p, &t)| (p, t))
        .collect();
    let true_distortion = local_distortion(
        (dx, nx),
        (dy, ny, (areas.0 / areas.1).sqrt()),
        &matched,
        TRUTH_RADIUS * areas.0.sqrt(),
    );
    let distorted: Vec<bool> = true_distortion
        .iter()
        .map(|&d| d > TRUTH_THRESHOLD)
        .collect();
    let at = |field: &[f64]| -> Vec<f64> { matched.iter().map(|m| field[m.0 as usize]).collect() };
    let count = |f: &dyn Fn(usize) -> bool| (0..matched.len()).filter(|&i| f(i)).count();
    let flagged = |i: usize| stable.mask[matched[i].0 as usize];
    let share = |a: usize, b: usize| (b > 0).then(|| a as f64 / b as f64);
    let kept = count(&|i| !distorted[i]);
    let hits = count(&|i| flagged(i) && !distorted[i]);
    Ok(StableValidation {
        distorted: share(matched.len() - kept, matched.len()).unwrap_or(0.0),
        auc_stability: roc_auc(&at(stability), &distorted),
        auc_local_distortion: roc_auc(&at(&stable.local_distortion), &distorted),
        precision: share(hits, count(&flagged)),
        recall: share(hits, kept),
    })
}

/// The spectral stability field of X under a given map (e.g. ground truth), free of eigenvector
/// order and sign: with C = Φ_Xᵀ Φ_Y\[π\] (k × k, the functional map of π), the residual
/// |Φ_X(p) C − Φ_Y(π(p))|₂ scaled by √n_Y (unit mean square eigenvectors) at each vertex of X.
pub fn stability_under_map(
    x: &isoscope_spectral::Spectrum,
    y: &isoscope_spectral::Spectrum,
    map: &[u32],
    k: usize,
) -> Vec<f64> {
    let k = k.min(x.k()).min(y.k());
    let nx = x.n;
    let mut c = vec![0.0f64; k * k];
    for p in 0..nx {
        let q = map[p] as usize;
        for i in 0..k {
            let xi = x.vector(i)[p];
            for j in 0..k {
                c[i * k + j] += xi * y.vector(j)[q];
            }
        }
    }
    let scale = (y.n as f64).sqrt();
    (0..nx)
        .into_par_iter()
        .map(|p| {
            let q = map[p] as usize;
            (0..k)
                .map(|j| {
                    let pred: f64 = (0..k).map(|i| x.vector(i)[p] * c[i * k + j]).sum();
                    let r = (pred - y.vector(j)[q]) * scale;
                    r * r
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance matrix of points at coordinates `c` on a line.
    fn line(c: &[f64]) -> Vec<f32> {
        let n = c.len();
        (0..n * n)
            .map(|i| (c[i / n] - c[i % n]).abs() as f32)
            .collect()
    }

    /// A one-vector "spectrum" whose vector is the coordinate, normalised.
    fn coordinate_spectrum(c: &[f64]) -> Spectrum {
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        Spectrum {
            values: vec![1.0],
            vectors: c.iter().map(|v| v / norm).collect(),
            n: c.len(),
        }
    }

    #[test]
    fn an_isometric_map_has_no_local_distortion_and_the_mask_follows_epsilon() {
        // Points on a line; Y = X stretched by 2 on the right half.
        let x: Vec<f64> = (0..6).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&v| if v <= 2.0 { v } else { 2.0 + 2.0 * (v - 2.0) })
            .collect();
        let (dx, dy) = (line(&x), line(&x));
        let id: Vec<u32> = (0..6).collect();
        let stab = vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
        let options = StableOptions {
            epsilon: Some(0.25),
            radius: 1.5,
            k0: 1,
            y_to_x: 1.0,
        };
        let sy = coordinate_spectrum(&x);
        let s = stable_regions(&dx, &dy, &sy, &id, &stab, options);
        assert!(s.local_distortion.iter().all(|&d| d == 0.0));
        assert_eq!(s.mask, vec![true, true, true, false, false, false]);
        assert!((s.sum - 0.3).abs() < 1e-12 && (s.share - 0.5).abs() < 1e-12);
        // The ring [0.75, 1.5] holds each point's neighbours at 1: stretched twice right of 2.
        let dy = line(&y);
        let s = stable_regions(&dx, &dy, &sy, &id, &stab, options);
        assert_eq!(s.local_distortion[0], 0.0);
        assert_eq!(s.local_distortion[2], 0.5);
        assert_eq!(s.local_distortion[5], 1.0);
        // Validated against the identity as the truth: the stretched points are the distorted
        // ones, and a field rising to the right finds them.
        let area = (1.5 / TRUTH_RADIUS).powi(2);
        let v = validate(&dx, &dy, (6, 6), (&id, &id), (&stab, &s), (area, area)).unwrap();
        assert!((v.distorted - 4.0 / 6.0).abs() < 1e-12, "{v:?}");
        assert_eq!(v.auc_stability, Some(1.0));
        assert_eq!(v.auc_local_distortion, Some(1.0));
        // S_XY = {0, 1, 2}: of those 0 and 1 undistorted; both undistorted points flagged.
        assert_eq!(v.precision, Some(2.0 / 3.0));
        assert_eq!(v.recall, Some(1.0));
    }

    #[test]
    fn the_displacement_epsilon_is_the_mismatch_of_a_move_by_the_radius() {
        let c: Vec<f64> = (0..40).map(|i| i as f64).collect();
        let (d, s) = (line(&c), coordinate_spectrum(&c));
        let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        // Ring [1.5, 2.5] around each point: the points 2 away, Φ̄ differing by 2·√n / norm.
        let e = displacement_epsilon(&d, &s, 10, 2.0);
        assert!((e - 2.0 * 40f64.sqrt() / norm).abs() < 1e-12, "{e}");
        assert!(displacement_epsilon(&d, &s, 10, 8.0) > 3.9 * e);
        // With the default ε, S_XY is where the stability is at most that.
        let stab: Vec<f64> = (0..40)
            .map(|i| if i < 10 { 0.5 * e } else { 2.0 * e })
            .collect();
        let id: Vec<u32> = (0..40).collect();
        let options = StableOptions {
            epsilon: None,
            radius: 2.0,
            k0: 1,
            y_to_x: 1.0,
        };
        let r = stable_regions(&d, &d, &s, &id, &stab, options);
        assert_eq!(r.epsilon, e);
        assert_eq!(r.share, 0.25);
    }
}
