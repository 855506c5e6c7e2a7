//! Correspondence X → Y between two (near-)isometric shapes with no prior map, no landmarks and
//! no use of vertex order: only the two distance matrices and their spectra.
//!
//! 1. Embeddings: p ↦ (√|λ_j| φ_j(p))_{j<k0} for each shape, divided by area^¼. This is
//!    independent of the sampling density (φ ~ 1/√n, λ ~ n·mean distance) and of scale, so the
//!    two clouds are comparable up to the sign of each eigenvector (and rotations within nearly
//!    repeated eigenvalues, left to step 4).
//! 2. Matching: eigenvalues of two poses can swap order where they are close, so each of X's
//!    first k0 eigenvectors is paired with one of Y's by their value distributions (the
//!    1-Wasserstein distance between the quantiles of √n·φ, with the better sign), among Y's
//!    eigenvalues of the same sign within 30 % after normalising by n·√area — greedily, cheapest
//!    pair first; the Perron vectors pair with each other.
//!    Signs: both spectra follow the third-moment convention (isoscope_spectral::eigen), and the
//!    pairing keeps the better sign, which is reliable wherever the distribution is skewed. The
//!    `free` pairs least skewed on either shape take both signs: 2^free hypotheses.
//! 3. Score: each hypothesis maps a sample of X's vertices to their nearest neighbours in Y's
//!    embedding and is scored by the geodesic distortion mean |D_X(p,q) − D_Y(π(p),π(q))| /
//!    mean D_X on sampled pairs — where D_g itself decides between hypotheses — plus
//!    [`SearchOptions::balls`]`.score` times the mismatch of the vertices' geodesic ball areas
//!    ([`crate::ball_area`], also read from D_g): local geometry, which tells apart maps that
//!    distort the global distances alike (BCICP FAUST: a body turned around, face onto the back
//!    of the head; TOSCA cats, whose poses stretch so that the truth distorts as much as a leg
//!    sent onto the tail). Every map below is scored the same way.
//! 4. Look at the best `candidates` (16) with one refinement round, refine the best `finalists`
//!    (2) of those — and, with the meshes, the best by score plus [`ORIENTATION_WEIGHT`] times
//!    the orientation's indecision and the best by that plus [`BULGE_WEIGHT`] times the bulges'
//!    mismatch, where they are not among them — to the end (functional maps,
//!    growing k: [`crate::refine::refine_map`],
//!    the ball areas appended to both eigenbases as coordinates, weighted by
//!    [`SearchOptions::balls`]`.coordinates` / √n_Y, so that the nearest neighbour must agree on
//!    local geometry too: FAUST tr_reg_002 → 003 0.097 → 0.018 mean error, TOSCA cat1 → cat5
//!    0.117 → 0.064), then correct each by geodesic distances to anchors
//!    ([`crate::distance_refine`]). With [`SearchOptions::coarse_search`], steps 2–4 run again
//!    on fewer eigenvectors and its finalists join. With the meshes, each finalist is sharpened
//!    locally and joined by its twin turned by Y's own turn t_Y where one is found
//!    ([`crate::turn`]: a body turned around — limbs on their twins, torso back to front — is
//!    t_Y∘π for the right π, and the search finds it more easily than π; tuning half, FAUST 96
//!    pairs: 11 flips → 8). The finalist with the best score plus [`ORIENTATION_WEIGHT`] times
//!    its orientation's indecision plus [`BULGE_WEIGHT`] times its bulges' mismatch
//!    ([`crate::bulge`]) wins: a body turned around distorts D_g as little as the truth, but
//!    its triangles' images are less consistently oriented, and it carries the nose onto the
//!    back of the head and toes onto heels. Orientation otherwise
//!    plays no part in the search: D_g decides the map up to its mirror image, step 5 decides
//!    the mirror. With [`SearchOptions::reverse`], steps 1–4 also run from Y to X and their best
//!    map, inverted (each vertex of X to the vertex of Y whose image lies nearest it), is
//!    sharpened and chosen among the finalists the same way: the search is not symmetric (it
//!    queries X's vertices in Y's embedding), and where one direction misses the basin the
//!    other often finds it (tuning half: TOSCA cat1 → cat10 0.307 → 0.031).
//! 5. A shape's intrinsic symmetry makes a map and its mirror image equally good to D_g, and
//!    the refinements settle as readily on maps mirrored in part (arms on their twins, legs
//!    right). Given the two meshes ([`Shape::surface`]), the patches of the map whose images
//!    reverse the orientation are carried over by Y's own symmetry map ([`crate::mirror`],
//!    Y's symmetry from [`symmetry_map`] with [`SearchOptions::for_mirror`], found in step 4's
//!    search for Y's turn: the two searches score the same sign patterns). The decision is the orientation's alone: no distortion test follows,
//!    since where two poses are not isometric the mirror image can distort less than the truth.
//!    Without meshes, which of the two comes out is not defined (evaluation forgives the flip
//!    and counts it).
//! 6. The map is sharpened locally by distances to each vertex's nearest anchors
//!    ([`crate::local_refine`]): the steps before find the right part of Y for every vertex,
//!    this one the right vertex; it also mends the seams between repaired and kept patches.
//! 7. A map that leaves parts of Y bare (a part of X doubled onto another's image: a cat's hind
//!    leg on its twin) has them filled by the patches of X that fit there better
//!    ([`crate::coverage`]), sharpened by a tethered local refinement, and the result is taken if
//!    it covers at least [`crate::coverage::COVERAGE_GAIN`] more of Y, scores within
//!    [`crate::coverage::COVERAGE_SLACK`] and keeps the orientation as the map did.
//! 8. Every step before is driven by D_g, and between poses that are not quite isometric the map
//!    that distorts D_g least crowds parts of X onto part of their image and leaves the rest of
//!    Y bare. The balanced refinement ([`crate::balance`]) places the local refinement's anchors
//!    by an area-balanced transport instead of each vertex's own best image, and the local
//!    refinement runs again from there.
//! 9. With the meshes, ZoomOut in their Laplace–Beltrami eigenbases ([`crate::zoomout`]):
//!    the Laplacian's eigenfunctions stretch with a stretched limb where D_g's distances do
//!    not, so the map that carries X's onto Y's follows the truth where steps 4–8 slide.
//!
//! [`Correspondence::stages`] has the wall time of each step.

use std::borrow::Cow;
use std::sync::OnceLock;

use isoscope_spectral::{LaplaceBeltrami, Spectrum, laplace_beltrami};

use rayon::prelude::*;

use crate::balance::balance;
use crate::ball_area::BallAreas;
use crate::bulge::Bulges;
use crate::control::{CancelOnly, Cancelled, Control, Unattended};
use crate::coverage::{
    COVERAGE_GAIN, COVERAGE_SLACK, fill_uncovered_in, uncovered_fraction_within,
};
use crate::distance_refine::{Pair, farthest_points, refine_by_distances_in};
use crate::distortion::{
    asymmetry, distortion, free_eigenvectors, sample_pairs, sampled_vertices, sign_pattern,
};
use crate::embedding::Embedding;
use crate::error::{AnalysisError, check_inputs};
use crate::local_refine::LocalRefiner;
use crate::mirror;
use crate::nearest::{nearest_dense, nearest_under_patterns};
use crate::options::CorrespondenceOptions;
use crate::orientation::Orientation;
use crate::refine::{
    Also, Extra, MAP_SAMPLE_FACTOR, Scored, SearchOptions, refine_candidates, refine_map,
};
use crate::stages::Stages;
use crate::symmetry::{
    Known, SymmetryMap, mirror_and_turn_checked, still_share, symmetry_knowing, turn_checked,
};
use crate::turn;
use crate::zoomout::zoomout;
use isoscope_mesh::{TriMesh, VertexAreaKind};

/// Weight of an orientation's indecision, 1 − |2f − 1| with f the fraction of X's area whose
/// orientation a finalist keeps ([`Orientation::preserved`]), in the choice between finalists.
/// A map that is right, or the right map's mirror image, is consistently oriented (tuning half,
/// FAUST tr_reg_021 → 023: f = 0.87, its mirror 0.12); one turned around — limbs on their twins,
/// the torso back to front, which D_g and the ball areas rank as well or better — is not (0.70,
/// 0.31). 0.05 was too little on that pair; with 0.1, tr_reg_002 → 007 went from a turned map
/// (0.549 mean error, flips counted) to 0.097.
/// The same sum picks one more finalist among the candidates (step 4): a body turned around can
/// fill both finalists' places (tuning half, FAUST: 32 pairs 0.072 → 0.047 mean error with flips
/// counted, 3 → 1 flips; TOSCA unchanged, 0.051). Ranking the candidates by it alone was worse:
/// a coarse map's orientation is noisy, and the right candidate of tr_reg_000 → 020 lost its
/// place (0.017 → 0.373).
pub const ORIENTATION_WEIGHT: f64 = 0.1;

/// Weight of the bulges' mismatch ([`Bulges::mismatch`]: the local extrinsic shape, summed over
/// three scales) in the choice between finalists, beside the score and the orientation's
/// indecision. A body turned around keeps the orientation and distorts D_g about as little as
/// the truth, but carries the nose onto the back of the head and toes onto heels.
/// The same sum picks one more finalist among the candidates (step 4), beside the one the
/// indecision picks (tuning half: FAUST 96 pairs 0.0525 → 0.0475 mean error with flips counted,
/// 2 → 1 flips, 0.0444 → 0.0438 forgiven; TOSCA 83 pairs 0.0512 → 0.0516). In place of that one
/// it was worse (0.0485 counted, 0.0448 forgiven): a coarse map's bulges are noisy.
pub const BULGE_WEIGHT: f64 = 4.0;

/// Y's vertices (farthest points by D_Y) among which a sign pattern's sampled vertices find
/// their images: a pattern's score only ranks it for refinement, and a brute-force search over
/// every vertex of Y for 2^free patterns cost more than the rest of the search.
pub const PATTERN_TARGETS: usize = 1024;

/// One side of a correspondence.
#[derive(Debug, Clone, Copy)]
pub struct Shape<'a> {
    /// Its distance matrix (row-major, square, symmetric).
    pub distances: &'a [f32],
    /// The spectrum of its raw kernel (|λ| descending).
    pub spectrum: &'a Spectrum,
    /// Its surface area.
    pub area: f64,
    /// Its mesh, consistently oriented, for the orientation test (None on either side: the map
    /// may come out as the mirror image).
    pub surface: Option<&'a TriMesh>,
    /// A cell for its symmetry map as the orientation repair computes it
    /// ([`SearchOptions::for_mirror`]), filled on first need and reused by later pairs with this
    /// shape (None: computed each time it is needed).
    pub symmetry: Option<&'a OnceLock<SymmetryMap>>,
    /// A cell for its turn ([`crate::turn`], step 4), as `symmetry` is for its symmetry map.
    pub turn: Option<&'a OnceLock<SymmetryMap>>,
    /// A cell for its Laplace–Beltrami basis (step 9), filled on first need and reused by later
    /// pairs with this shape; one with fewer eigenpairs than ZoomOut asks for is not used.
    pub laplace: Option<&'a OnceLock<LaplaceBeltrami>>,
}

/// A map X → Y and its measures.
#[derive(Debug, Clone, PartialEq)]
pub struct Correspondence {
    /// `map[p]`: the vertex of Y matched to vertex p of X.
    pub map: Vec<u32>,
    /// Sign of each of the first k0 eigenvectors of Y relative to X's under the map (the sign
    /// of Σ_p φ_X(p)·φ_Y(π(p))).
    pub signs: Vec<f64>,
    /// Geodesic distortion of the map on the sample (relative to the mean distance of X).
    pub distortion: f64,
    /// The paper's correspondence error C_XY = Σ_{k≤k0} |Φ̄_X^k − Φ̄_Y^k∘π|_2 with Φ̄ = √n·φ (unit
    /// mean square, so shapes of different vertex counts compare) and the signs above.
    pub c_xy: f64,
    /// Per vertex of X: |Φ̄_X(p) − Φ̄_Y(π(p))|_2 over the first k0 eigenvectors — small where the
    /// two shapes agree (the stability field of the paper's eq. stable).
    pub stability: Vec<f64>,
    /// Patches of X carried over by Y's symmetry because the map reversed their orientation
    /// (step 5; 0 without the meshes).
    pub mirrored_patches: usize,
    /// Wall time of each step.
    pub stages: Stages,
}

/// Quantiles of √n·φ at `m` evenly spaced levels: a value distribution comparable across
/// vertex counts.
fn quantiles(v: &[f64], m: usize) -> Vec<f64> {
    let mut s: Vec<f64> = v.iter().map(|x| x * (v.len() as f64).sqrt()).collect();
    s.sort_by(f64::total_cmp);
    (0..m)
        .map(|i| s[((i as f64 + 0.5) / m as f64 * s.len() as f64) as usize])
        .collect()
}

/// Y's spectrum reordered and re-signed so that its eigenvector j matches X's eigenvector j for
/// j < k0 (step 2 of the module doc); the unmatched ones follow in their own order.
fn match_eigenvectors(x: &Spectrum, y: &Spectrum, k0: usize) -> Spectrum {
    const M: usize = 256;
    let norm = |s: &Spectrum, j: usize| s.values[j] / s.n as f64;
    let qx: Vec<Vec<f64>> = (0..k0).map(|i| quantiles(x.vector(i), M)).collect();
    let qy: Vec<Vec<f64>> = (0..y.k()).map(|j| quantiles(y.vector(j), M)).collect();
    let w1 = |a: &[f64], b: &[f64], sign: f64| -> f64 {
        // The quantiles of −φ are the reversed, negated quantiles of φ.
        (0..M)
            .map(|i| {
                let bv = if sign > 0.0 { b[i] } else { -b[M - 1 - i] };
                (a[i] - bv).abs()
            })
            .sum::<f64>()
            / M as f64
    };
    // The eigenvalue scale of each shape: its Perron value.
    let (px, py) = (norm(x, 0).abs(), norm(y, 0).abs());
    let mut costs: Vec<(f64, usize, usize, f64)> = Vec::new();
    for i in 1..k0 {
        let li = norm(x, i) / px;
        for j in 1..y.k() {
            let lj = norm(y, j) / py;
            if li.signum() != lj.signum() || (li - lj).abs() > 0.3 * li.abs() {
                continue;
            }
            let (plus, minus) = (w1(&qx[i], &qy[j], 1.0), w1(&qx[i], &qy[j], -1.0));
            let sign = if plus <= minus { 1.0 } else { -1.0 };
            costs.push((plus.min(minus), i, j, sign));
        }
    }
    costs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut pick: Vec<Option<(usize, f64)>> = vec![None; k0];
    pick[0] = Some((0, 1.0));
    let mut used = vec![false; y.k()];
    used[0] = true;
    for &(_, i, j, sign) in &costs {
        if pick[i].is_none() && !used[j] {
            pick[i] = Some((j, sign));
            used[j] = true;
        }
    }
    // X's eigenvectors without a partner within the window take the nearest unused index.
    for i in 0..k0 {
        if pick[i].is_none() {
            let j = (0..y.k())
                .filter(|&j| !used[j])
                .min_by_key(|&j| j.abs_diff(i))
                .expect("Y has at least k0 eigenvectors");
            pick[i] = Some((j, 1.0));
            used[j] = true;
        }
    }
    let mut order: Vec<(usize, f64)> = pick.into_iter().map(|p| p.expect("picked")).collect();
    order.extend((0..y.k()).filter(|&j| !used[j]).map(|j| (j, 1.0)));
    let n = y.n;
    let mut vectors = Vec::with_capacity(n * order.len());
    for &(j, sign) in &order {
        vectors.extend(y.vector(j).iter().map(|v| sign * v));
    }
    tracing::debug!(?order, "eigenvector matching");
    Spectrum {
        values: order.iter().map(|&(j, _)| y.values[j]).collect(),
        vectors,
        n,
    }
}

/// The correspondence from X to Y (module doc); an error when a shape's distances, spectrum
/// and mesh disagree in size.
pub fn correspond(
    x: Shape<'_>,
    y: Shape<'_>,
    options: CorrespondenceOptions,
) -> Result<Correspondence, AnalysisError> {
    correspond_with(x, y, options, &Unattended)
}

/// [`correspond`] reporting each stage to `control` and stopping between stages when it asks.
pub fn correspond_with(
    x: Shape<'_>,
    y: Shape<'_>,
    options: CorrespondenceOptions,
    control: &dyn Control,
) -> Result<Correspondence, AnalysisError> {
    check_inputs("X", x.distances, x.spectrum, x.surface, Some(x.area))?;
    check_inputs("Y", y.distances, y.spectrum, y.surface, Some(y.area))?;
    Ok(correspond_checked(x, y, options.search(), control)?)
}

/// [`correspond_with`] on inputs checked already.
fn correspond_checked(
    x: Shape<'_>,
    y: Shape<'_>,
    options: SearchOptions,
    control: &dyn Control,
) -> Result<Correspondence, Cancelled> {
    let mut stages = Stages::default();
    let (dx, dy) = (x.distances, y.distances);
    let (area_x, area_y) = (x.area, y.area);
    let orientation = match (x.surface, y.surface) {
        (Some(sx), Some(sy)) if options.orientation => Some(Orientation::new(sx, sy)),
        _ => None,
    };
    let balls = |shape: &Shape<'_>| match shape.surface {
        Some(s) => BallAreas::new(
            shape.distances,
            shape.spectrum.n,
            &s.vertex_areas(VertexAreaKind::Barycentric),
        ),
        None => BallAreas::uniform(shape.distances, shape.spectrum.n, shape.area),
    };
    let balls = stages.step(control, "ball areas", || (balls(&x), balls(&y)))?;
    let beta = options.balls.coordinates / (y.spectrum.n as f64).sqrt();
    let extras = (balls.0.weighted(beta), balls.1.weighted(beta));
    let extra: Extra<'_> = (beta > 0.0).then_some((&extras.0, &extras.1));
    let (surface_x, surface_y) = (x.surface, y.surface);
    // Y's symmetry, where no cell is given, kept here once found (with its turn, step 4).
    let own_y = OnceLock::new();
    let (cell_x, cell_y) = (x.symmetry, y.symmetry.unwrap_or(&own_y));
    let turn_cell = y.turn;
    let laplace_cells = (x.laplace, y.laplace);
    let (x, y) = (x.spectrum, y.spectrum);
    let (nx, ny) = (x.n, y.n);
    assert_eq!(
        dx.len(),
        nx * nx,
        "X's distance matrix and spectrum disagree"
    );
    assert_eq!(
        dy.len(),
        ny * ny,
        "Y's distance matrix and spectrum disagree"
    );
    let k0 = options.k0.min(x.k()).min(y.k()).max(1);
    // The two matrices with their scale, measured once for every refinement below.
    let pair = Pair::new(dx, nx, dy, ny);
    let pairs = sample_pairs(nx, MAP_SAMPLE_FACTOR * options.sample_pairs.max(1));
    let scored_balls = (&balls.0, &balls.1, options.balls.score);
    // Steps 2–4: the sign searches decide the map up to its mirror image; orientation plays no
    // part in them (step 5 decides it).
    // How undecided a map's orientation is, weighted (0 without the meshes).
    let indecision = |map: &[u32]| match orientation.as_ref() {
        Some(o) => {
            let f = o.preserved(map);
            ORIENTATION_WEIGHT * (1.0 - (2.0 * f - 1.0).abs())
        }
        _ => 0.0,
    };
    // With the meshes, each finalist is sharpened (step 6) before the choice and scored again:
    // a map's orientation is decisive only once it is precise (tuning half: the seven worst
    // FAUST pairs 0.307 → 0.222 mean error with flips counted, every fourth TOSCA pair 0.049 →
    // 0.046).
    let sharpen = orientation.is_some();
    // The vertices' bulges (crate::bulge), where the finalists are sharpened: they take part in
    // the choice of the search's extra finalist and in the choice between the finalists.
    let bulges = match (surface_x, surface_y, sharpen) {
        (Some(mx), Some(my), true) => Some(stages.step(control, "bulges", || {
            let of = |m: &TriMesh, d: &[f32]| {
                Bulges::new(m, d, &m.vertex_areas(VertexAreaKind::Barycentric))
            };
            rayon::join(|| of(mx, dx), || of(my, dy))
        })?),
        _ => None,
    };
    let bulged = |map: &[u32]| match bulges.as_ref() {
        Some((bx, by)) => BULGE_WEIGHT * bx.mismatch(by, map),
        None => 0.0,
    };
    // What picks the search's extra finalist beside its score: the indecision and the bulges.
    let beside = |map: &[u32]| indecision(map) + bulged(map);
    // Step 6's neighbourhoods, shared by every local refinement below (and by Y's self-maps).
    let local = stages.step(control, "local neighbourhoods", || {
        LocalRefiner::new(pair, options.local)
    })?;
    // The searches X → Y (and Y → X) and Y's self-maps (its turn and symmetry, step 4) need
    // nothing of each other: they run side by side, each parallel inside, so one's sequential
    // parts leave the other the idle core. Their stages are timed apart (they overlap).
    let searched = || -> Result<(Searched, Stages), Cancelled> {
        // X → Y, and where asked Y → X (its best map inverted joins the finalists).
        let forward = || -> Result<(Searched, Stages), Cancelled> {
            let mut stages = Stages::default();
            let finished: Searched = stages.step(control, "search", || {
                options
                    .searches(x.k().min(y.k()))
                    .into_iter()
                    .flat_map(|(k, free)| {
                        let finished = sign_search(
                            pair,
                            (dx, x, area_x),
                            (dy, y, area_y),
                            scored_balls,
                            options,
                            (k, free),
                            (extra, &[&indecision, &beside]),
                        );
                        let best = finished.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
                        tracing::debug!(k0 = k, free, score = best, "correspondence search");
                        finished
                    })
                    .collect()
            })?;
            Ok((finished, stages))
        };
        let reverse = || -> Result<(Searched, Stages), Cancelled> {
            let mut stages = Stages::default();
            if !options.reverse {
                return Ok((Vec::new(), stages));
            }
            // Beside the forward search, which reports its stage: cancel requests only.
            let beside_control = CancelOnly(control);
            let reversed = stages.step(&beside_control, "reverse search", || {
                let extra_r: Extra<'_> = (beta > 0.0).then_some((&extras.1, &extras.0));
                let balls_r = (&balls.1, &balls.0, options.balls.score);
                let (k, free) = options.searches(x.k().min(y.k()))[0];
                let reverse_options = SearchOptions {
                    finalists: options.reverse_finalists.max(1),
                    ..options
                };
                let found = sign_search(
                    pair.reversed(),
                    (dy, y, area_y),
                    (dx, x, area_x),
                    balls_r,
                    reverse_options,
                    (k, free),
                    (extra_r, &[]),
                );
                found
                    .into_iter()
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(score, kept, map)| (score, kept, inverted(&map, dx, nx)))
            })?;
            tracing::debug!(score = reversed.as_ref().map(|r| r.0), "reverse search");
            Ok((reversed.into_iter().collect(), stages))
        };
        let (forward, reverse) = rayon::join(forward, reverse);
        let ((mut finished, mut stages), (reversed, reverse_stages)) = (forward?, reverse?);
        finished.extend(reversed);
        stages.entries.extend(reverse_stages.entries);
        Ok((finished, stages))
    };
    // Y's turn (crate::turn), where the finalists are sharpened: each finalist turned by it
    // competes beside it. Found with Y's symmetry (step 5) in one search where that is not
    // known yet.
    let turned = || -> Result<(Option<SymmetryMap>, Stages), Cancelled> {
        let mut stages = Stages::default();
        let (Some(mesh_y), true) = (surface_y, sharpen) else {
            return Ok((None, stages));
        };
        // Beside the searches, which report their stages: cancel requests only.
        let beside_control = CancelOnly(control);
        let t = stages.step(&beside_control, "self-maps of Y", || {
            in_cell(turn_cell, || {
                if cell_y.get().is_some() {
                    return turn_checked(
                        dy,
                        y,
                        Some(mesh_y),
                        SearchOptions::for_turn(),
                        &Unattended,
                    );
                }
                // Y's ball areas and nearest-vertex lists, as computed above.
                let known = Known {
                    balls: Some(&balls.1),
                    around: Some(local.around()),
                };
                let (mirror, turn) =
                    mirror_and_turn_checked(dy, y, Some(mesh_y), known, &Unattended)?;
                let _ = cell_y.set(mirror);
                Ok(turn)
            })
        })?;
        let keeps = !Orientation::new(mesh_y, mesh_y).reverses(&t.map);
        let still = still_share(dy, ny, &t.map);
        let plausible = turn::plausible(&t, keeps, still);
        tracing::debug!(
            distortion = t.distortion,
            keeps,
            still,
            plausible,
            "Y's turn"
        );
        Ok((plausible.then_some(t), stages))
    };
    let (searched, turned) = rayon::join(searched, turned);
    let ((finished, searched_stages), (turn_y, turned_stages)) = (searched?, turned?);
    stages.entries.extend(searched_stages.entries);
    stages.entries.extend(turned_stages.entries);
    // Among the finalists, with the meshes: the score plus ORIENTATION_WEIGHT times the
    // indecision of the orientation (either orientation is fine: step 5 mends a mirror image)
    // plus the bulges' mismatch, each finalist sharpened first (above).
    let finished: Vec<(f64, Vec<u32>)> = stages.step(control, "finalists sharpened", || {
        // The finalists side by side (a refinement has sequential parts between its rounds).
        finished
            .into_par_iter()
            .flat_map_iter(|(score, _, map)| {
                if !sharpen {
                    return vec![(score + indecision(&map), map)];
                }
                let map = local.refine(map, false);
                let turned = turn_y
                    .as_ref()
                    .map(|t| local.refine(turn::turned(&map, &t.map), false));
                std::iter::once(map)
                    .chain(turned)
                    .enumerate()
                    .map(|(i, map)| {
                        let sharpened = map_score((dx, nx, dy, ny), scored_balls, &pairs, &map);
                        let (turned, undecided, bulged) = (i > 0, indecision(&map), bulged(&map));
                        tracing::debug!(score, sharpened, turned, undecided, bulged, "finalist");
                        (sharpened + undecided + bulged, map)
                    })
                    .collect()
            })
            .collect()
    })?;
    let (_, mut map) = finished
        .into_iter()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("at least the main search");
    // Step 5: the patches of the map that reverse the orientation are carried over by the
    // shapes' symmetries (crate::mirror).
    let mut mirrored_patches = 0;
    if let Some(o) = orientation.as_ref() {
        let patch = stages.step(control, "patches", || {
            mirror::patches(dx, nx, mirror::PATCHES)
        })?;
        let votes = mirror::patch_votes(o, &patch, &map);
        if mirror::any_reversed(&votes) {
            let plausible = |s: &SymmetryMap, mesh: Option<&TriMesh>| {
                let reverses = mesh.is_some_and(|m| Orientation::new(m, m).reverses(&s.map));
                mirror::plausible(s.distortion, &s.map, reverses)
            };
            // Each shape's ball areas as computed above (and Y's nearest-vertex lists): the
            // same maps as computed afresh.
            let symmetry_of = |d: &[f32], s: &Spectrum, mesh, cell, known| {
                in_cell(cell, || {
                    let options = SearchOptions::for_mirror();
                    symmetry_knowing(d, s, mesh, options, known, &Unattended)
                })
            };
            let known_y = Known {
                balls: Some(&balls.1),
                around: Some(local.around()),
            };
            let sym_y = stages.step(control, "symmetry of Y", || {
                symmetry_of(dy, y, surface_y, Some(cell_y), known_y)
            })?;
            let y_ok = plausible(&sym_y, surface_y);
            // X's symmetry, where it may be needed: Y's is implausible or not clearly right.
            let sym_x = if !y_ok || sym_y.distortion > mirror::RIGHT_SYMMETRY_DISTORTION {
                Some(stages.step(control, "symmetry of X", || {
                    let known_x = Known {
                        balls: Some(&balls.0),
                        around: None,
                    };
                    symmetry_of(dx, x, surface_x, cell_x, known_x)
                })?)
            } else {
                None
            };
            let x_ok = sym_x.as_ref().is_some_and(|s| plausible(s, surface_x));
            let x_distortion = sym_x.as_ref().map_or(f64::NAN, |s| s.distortion);
            tracing::debug!(
                y_distortion = sym_y.distortion,
                x_distortion,
                y_ok,
                x_ok,
                "symmetries for the orientation repair"
            );
            // Y's symmetry composed after the map (π(p) ← s_Y(π(p))), or X's before it
            // (π(p) ← π(s_X(p))) where Y's is the far more distorted (mirror::repair_mixed) or
            // Y's search failed (an asymmetric pose); none where both did.
            let repaired = match (y_ok, sym_x.as_ref().filter(|_| x_ok)) {
                (true, Some(sym_x)) => Some(mirror::repair_mixed(
                    &votes,
                    &patch,
                    &map,
                    (dy, ny),
                    (&sym_y.map, &sym_x.map),
                    sym_y.distortion > mirror::PREFER_X_RATIO * sym_x.distortion,
                )),
                (true, None) => Some(mirror::repair(&votes, &patch, &map, &sym_y.map)),
                (false, Some(sym_x)) => {
                    Some(mirror::repair_before(&votes, &patch, &map, &sym_x.map))
                }
                (false, None) => None,
            };
            if let Some((repaired, moved)) = repaired {
                tracing::debug!(
                    moved,
                    preserved = o.preserved(&map),
                    repaired = o.preserved(&repaired),
                    "orientation repair"
                );
                mirrored_patches = moved;
                map = repaired;
            }
        }
    }
    // Step 6: sharpened locally by distances to each vertex's nearest anchors (again where
    // step 5 moved patches or the finalists were not sharpened).
    if mirrored_patches > 0 || !sharpen {
        map = stages.step(control, "local refinement", || local.refine(map, false))?;
    }
    // A finished map's score and whether it keeps the orientation.
    let final_score = |map: &[u32]| {
        let score = map_score((dx, nx, dy, ny), scored_balls, &pairs, map);
        (score, orientation.as_ref().is_none_or(|o| !o.reverses(map)))
    };
    // Step 7: the parts of Y left uncovered are filled where X's vertices fit there better; the
    // result, sharpened without drifting back, is kept if it covers more of Y, scores within the
    // slack and keeps the orientation as the map did.
    map = stages.step(control, "coverage", || {
        let Some(filled) = fill_uncovered_in(pair, &map, options.coverage) else {
            return map;
        };
        let filled = local.refine(filled, true);
        let radius = options.coverage.radius * pair.mean_y;
        let bare = |map: &[u32]| uncovered_fraction_within(dy, ny, map, radius);
        let (was, now) = (bare(&map), bare(&filled));
        let (before, after) = (final_score(&map), final_score(&filled));
        let taken = now <= was - COVERAGE_GAIN
            && after.0 <= COVERAGE_SLACK * before.0
            && after.1 == before.1;
        tracing::debug!(
            uncovered = was,
            filled = now,
            score = before.0,
            filled_score = after.0,
            taken,
            "coverage"
        );
        if taken { filled } else { map }
    })?;
    // Step 8: the anchors placed by an area-balanced assignment, then the local refinement
    // again (crate::balance).
    if options.balance.rounds > 0 {
        map = stages.step(control, "balance", || {
            let weights = |mesh: Option<&TriMesh>, n: usize| match mesh {
                Some(m) => m.vertex_areas(VertexAreaKind::Barycentric),
                None => vec![1.0; n],
            };
            let (wx, wy) = (weights(surface_x, nx), weights(surface_y, ny));
            let balanced = balance(&local, map, (&wx, &wy), area_x, options.balance);
            local.refine(balanced, false)
        })?;
    }
    // Step 9: ZoomOut in the meshes' Laplace–Beltrami eigenbases (crate::zoomout).
    let mut zoomed = false;
    if let (Some(mx), Some(my), true) = (surface_x, surface_y, options.zoomout.enabled()) {
        map = stages.step(control, "zoomout", || {
            let size = |m: &TriMesh| options.zoomout.basis_size(m.vertex_count());
            let lb = |m: &TriMesh, cell| laplace_basis_in(cell, m, size(m));
            match rayon::join(|| lb(mx, laplace_cells.0), || lb(my, laplace_cells.1)) {
                (Ok(bx), Ok(by)) => {
                    zoomed = true;
                    zoomout(&bx, &by, map, options.zoomout)
                }
                (Err(e), _) | (_, Err(e)) => {
                    tracing::warn!("no ZoomOut: {e}");
                    map
                }
            }
        })?;
    }
    // Step 10: ZoomOut's map sharpened by the local refinement once more (crate::zoomout,
    // `sharpen`).
    if zoomed && options.zoomout.sharpen {
        map = stages.step(control, "sharpened after ZoomOut", || {
            local.refine(map, false)
        })?;
    }
    let matched = match_eigenvectors(x, y, k0);
    let dist = distortion(dx, nx, dy, ny, &pairs, |p| map[p] as usize);
    let y = &matched;
    // Signs under the final map (the refinements may have moved it off the searched pattern,
    // e.g. to the mirror image): each eigenvector of Y against X's carried across the map.
    let signs: Vec<f64> = (0..k0)
        .map(|k| {
            let (vx, vy) = (x.vector(k), y.vector(k));
            let dot: f64 = (0..nx).map(|p| vx[p] * vy[map[p] as usize]).sum();
            if dot < 0.0 { -1.0 } else { 1.0 }
        })
        .collect();
    // C_XY and the stability field with Φ̄ = √n φ.
    let (sx, sy) = ((nx as f64).sqrt(), (ny as f64).sqrt());
    let mut c_xy = 0.0;
    let mut stability = vec![0.0f64; nx];
    for k in 0..k0 {
        let (vx, vy) = (x.vector(k), y.vector(k));
        let mut sq = 0.0;
        for p in 0..nx {
            let diff = signs[k] * sx * vx[p] - sy * vy[map[p] as usize];
            sq += diff * diff;
            stability[p] += diff * diff;
        }
        c_xy += (sq / nx as f64).sqrt();
    }
    stability.iter_mut().for_each(|s| *s = s.sqrt());
    tracing::debug!(distortion = dist, c_xy, "correspondence");
    Ok(Correspondence {
        map,
        signs,
        distortion: dist,
        c_xy,
        stability,
        mirrored_patches,
        stages,
    })
}

/// The map X → Y whose image of each vertex p of X is the vertex q of Y whose image under
/// `map_yx` (Y → X) is nearest p in X's distances `dx` (n_X × n_X).
fn inverted(map_yx: &[u32], dx: &[f32], nx: usize) -> Vec<u32> {
    (0..nx)
        .into_par_iter()
        .map(|p| {
            let row = &dx[p * nx..(p + 1) * nx];
            let mut best = (f32::INFINITY, 0u32);
            for (q, &to) in map_yx.iter().enumerate() {
                let d = row[to as usize];
                if d < best.0 {
                    best = (d, q as u32);
                }
            }
            best.1
        })
        .collect()
}

/// A mesh's first `k` Laplace–Beltrami eigenpairs from its cell (None: no cell), computed and
/// kept there on first need; a basis in the cell with fewer pairs is left and not used.
pub fn laplace_basis_in<'a>(
    cell: Option<&'a OnceLock<LaplaceBeltrami>>,
    mesh: &TriMesh,
    k: usize,
) -> isoscope_spectral::Result<Cow<'a, LaplaceBeltrami>> {
    if let Some(b) = cell.and_then(OnceLock::get).filter(|b| b.k() >= k) {
        return Ok(Cow::Borrowed(b));
    }
    let basis = laplace_beltrami(mesh, k, 1e-10)?;
    // Kept where the cell is empty (a fuller basis or another pair's may be there already).
    let Some(c) = cell else {
        return Ok(Cow::Owned(basis));
    };
    match c.set(basis) {
        Ok(()) => Ok(Cow::Borrowed(c.get().expect("just set"))),
        Err(basis) => Ok(Cow::Owned(basis)),
    }
}

/// A shape's self-map from its cell (None: no cell), computed on first need by an unattended
/// search and kept there. The search runs outside the cell, not in `get_or_init`: its parallel
/// loops let the thread take other queued work while it waits, such as another pair of a
/// benchmark that needs the same cell, which would then wait on its own thread for ever. Two
/// pairs that miss the cell at once both search (the same map: the search is deterministic),
/// and the first stored is kept.
fn in_cell(
    cell: Option<&OnceLock<SymmetryMap>>,
    search: impl FnOnce() -> Result<SymmetryMap, Cancelled>,
) -> SymmetryMap {
    let compute =
        || search().unwrap_or_else(|_| unreachable!("an unattended search is never cancelled"));
    match cell {
        Some(c) => match c.get() {
            Some(map) => map.clone(),
            None => {
                let map = compute();
                c.get_or_init(|| map).clone()
            }
        },
        None => compute(),
    }
}

/// The searches' finalists (score, keeps the orientation, map), before they are sharpened.
type Searched = Vec<Scored<Vec<u32>>>;

/// The two shapes' ball areas ([`crate::ball_area`]) and the weight of their mismatch in a score.
type Balls<'a> = (&'a BallAreas, &'a BallAreas, f64);

/// A whole map's score: its distortion on `pairs` plus the weighted mismatch of the ball areas
/// over every vertex of X.
fn map_score(
    (dx, nx, dy, ny): (&[f32], usize, &[f32], usize),
    (bx, by, weight): Balls<'_>,
    pairs: &[(usize, usize)],
    map: &[u32],
) -> f64 {
    let d = distortion(dx, nx, dy, ny, pairs, |p| map[p] as usize);
    if weight == 0.0 {
        return d;
    }
    d + weight * bx.mismatch(by, 0..nx, |p| map[p] as usize)
}

/// One side of a sign search: distance matrix, spectrum, area.
type Side<'a> = (&'a [f32], &'a Spectrum, f64);

/// One sign search on the first `k0` matched eigenvectors with `free_count` of them free: its
/// finalists, refined and finished, as (score, keeps the orientation, map).
fn sign_search(
    pair: Pair<'_>,
    (dx, x, area_x): Side<'_>,
    (dy, y, area_y): Side<'_>,
    balls: Balls<'_>,
    options: SearchOptions,
    (k0, free_count): (usize, usize),
    (extra, indecision): (Extra<'_>, Also<'_>),
) -> Vec<Scored<Vec<u32>>> {
    let (nx, ny) = (x.n, y.n);
    let matched = match_eigenvectors(x, y, k0);
    let y = &matched;
    let scale = |e: Embedding, area: f64| {
        let s = area.powf(-0.25);
        Embedding {
            coords: e.coords.iter().map(|c| c * s).collect(),
            ..e
        }
    };
    let ex = scale(Embedding::from_spectrum(x, k0), area_x);
    let ey = scale(Embedding::from_spectrum(y, k0), area_y);
    let skew: Vec<f64> = (0..k0)
        .map(|j| asymmetry(x.vector(j)).min(asymmetry(y.vector(j))))
        .collect();
    let free = free_eigenvectors(&skew, free_count);
    let pairs = sample_pairs(nx, options.sample_pairs.max(1));
    // Whole maps are cheap to score: a larger sample separates close finalists.
    let map_pairs = sample_pairs(nx, MAP_SAMPLE_FACTOR * options.sample_pairs.max(1));
    let sampled = sampled_vertices(&pairs);
    let sub = ex.subset(&sampled);
    let index_of = |p: usize| sampled.binary_search(&p).expect("sampled vertex");
    // A pattern's images are looked up among Y's PATTERN_TARGETS farthest points: a coarse
    // filter, refined after.
    let spot_ids = farthest_points(dy, ny, PATTERN_TARGETS);
    let spots = ey.subset(&spot_ids);
    let patterns: Vec<Vec<f64>> = (0u32..(1u32 << free.len()))
        .map(|pattern| sign_pattern(k0, &free, pattern))
        .collect();
    let found = nearest_under_patterns(&sub, &spots, &patterns);
    // Each pattern scored on its own (in parallel, kept in pattern order).
    let mut scored: Vec<(f64, Vec<f64>)> = patterns
        .into_par_iter()
        .zip(found)
        .map(|(signs, found)| {
            let image: Vec<u32> = found
                .into_iter()
                .map(|i| spot_ids[i as usize] as u32)
                .collect();
            let at = |p: usize| image[index_of(p)] as usize;
            let (bx, by, weight) = balls;
            let score = distortion(dx, nx, dy, ny, &pairs, at)
                + weight * bx.mismatch(by, sampled.iter().copied(), at);
            (score, signs)
        })
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut finished = refine_candidates(
        x,
        y,
        scored
            .into_iter()
            .take(options.candidates.max(1))
            .map(|(_, signs)| signs),
        |signs| nearest_dense(&ex.flipped(signs), &ey),
        (k0, options.rounds, options.finalists),
        |map| {
            let map = refine_by_distances_in(pair, map, options.distances);
            refine_map(x, y, map, x.k().min(y.k()), options.rounds, extra)
        },
        |map| map_score((dx, nx, dy, ny), balls, &map_pairs, map),
        (&[None], extra, false, indecision),
    );
    finished
        .pop()
        .expect("one preference")
        .into_iter()
        .map(|(score, kept, (_, map))| (score, kept, map))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_map_back_is_inverted_to_the_vertex_whose_image_is_nearest() {
        // Four vertices on a line, distances |p − q|; Y → X sends Y's three vertices to 3, 0, 1.
        let n: usize = 4;
        let dx: Vec<f32> = (0..n * n).map(|i| (i / n).abs_diff(i % n) as f32).collect();
        let back = [3u32, 0, 1];
        // 0 ← q 1 (image 0), 1 ← q 2 (image 1), 2 ← the first of the images at distance 1
        // (q 0 at 3, q 2 at 1), 3 ← q 0.
        assert_eq!(inverted(&back, &dx, n), vec![1, 2, 0, 0]);
    }

    #[test]
    fn a_self_map_needed_again_inside_its_own_search_does_not_wait_for_itself() {
        let map = |v: u32| SymmetryMap {
            map: vec![v; 3],
            signs: Vec::new(),
            asymmetry: Vec::new(),
            distortion: 0.0,
            measure: Vec::new(),
            epsilon: 0.0,
        };
        // The outer search needs the cell again inside (as a stolen task of another pair with
        // the same shape would): run apart, so that a wait on itself fails instead of hanging.
        let (done, finished) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let cell = OnceLock::new();
            let outer = in_cell(Some(&cell), || {
                let inner = in_cell(Some(&cell), || Ok(map(1)));
                assert_eq!(inner.map, [1, 1, 1]);
                Ok(map(2))
            });
            // The first stored wins; a later need reads the cell without searching.
            let again = in_cell(Some(&cell), || unreachable!("the cell is filled"));
            done.send((outer.map, again.map)).unwrap();
        });
        let (outer, again) = finished
            .recv_timeout(std::time::Duration::from_secs(20))
            .expect("no wait on itself");
        assert_eq!((outer, again), (vec![1; 3], vec![1; 3]));
    }

    #[test]
    fn a_shapes_basis_is_computed_once_into_its_cell_and_a_smaller_one_is_not_used() {
        let mesh = isoscope_mesh::shapes::creature(24, 0.0).mesh;
        assert!(matches!(
            laplace_basis_in(None, &mesh, 8).unwrap(),
            Cow::Owned(_)
        ));
        let cell = OnceLock::new();
        let first = laplace_basis_in(Some(&cell), &mesh, 8).unwrap();
        assert!(matches!(first, Cow::Borrowed(_)) && first.k() == 8);
        assert_eq!(cell.get().map(LaplaceBeltrami::k), Some(8));
        // Fewer pairs than the cell holds: the cell's; more: computed apart, the cell kept.
        assert!(matches!(
            laplace_basis_in(Some(&cell), &mesh, 6).unwrap(),
            Cow::Borrowed(_)
        ));
        let more = laplace_basis_in(Some(&cell), &mesh, 10).unwrap();
        assert!(matches!(more, Cow::Owned(_)) && more.k() == 10);
        assert_eq!(cell.get().map(LaplaceBeltrami::k), Some(8));
    }
}
