//! The intrinsic self-symmetry map p ↦ s(p) from the spectrum of D_g, with no prior map.
//!
//! An intrinsic symmetry s preserves D_g, so it permutes each eigenspace; for an eigenvalue that
//! is not repeated, φ∘s = ±φ. A reflection is therefore a sign pattern σ on the low-order
//! eigenvectors, and s(p) is the vertex whose embedding is nearest σ ⊙ Φ(p). Steps:
//!
//! 1. Candidates: an eigenvector flipped by the symmetry has a value distribution symmetric
//!    about 0; its *asymmetry* is the 1-Wasserstein distance between the values of φ and of −φ,
//!    relative to mean |φ|. The `free` eigenvectors of smallest asymmetry (Φ¹, the Perron vector,
//!    never: it is positive) take both signs, the others keep +1: 2^free patterns.
//! 2. Score: each pattern's map on a sample of vertex pairs by the geodesic distortion
//!    mean |D(p,q) − D(s(p),s(q))| / mean D(p,q); patterns whose map moves the sampled vertices
//!    by less than a tenth of the mean distance on average (the identity and maps near it, which
//!    distort little too) are not symmetries we look for. Given the mesh, the score adds
//!    [`SearchOptions::balls`]`.score` × the mismatch of the vertices' geodesic ball areas
//!    between p and s(p) ([`crate::ball_area`]: a symmetry keeps local geometry; the folds of
//!    FAUST tr_reg_027 and 028 do not). The lowest score wins.
//! 3. Refine (functional-map style, as in ZoomOut) — the best `candidates` patterns (16 by
//!    [`SearchOptions::for_symmetry`]) one round in the k0 basis, the `finalists` best of those
//!    (8) to the end: with the map, the k × k matrix
//!    C = Φ_kᵀ Φ_k\[s\] that carries the eigenvectors across it (which also rotates nearly repeated
//!    eigenvalues' subspaces correctly), then s(p) = nearest Φ_k(p) C, for k growing to the
//!    spectrum's size; given the mesh, with the ball areas as extra coordinates (×
//!    [`SearchOptions::balls`]`.coordinates` / √n), as in the correspondence. With them BCICP
//!    FAUST tr_reg_027 and 028 went from folds at 0.50 / 0.53 mean error to 0.029 / 0.027; six
//!    TOSCA shapes stayed at 0.003–0.009. With [`SearchOptions::involution`] (the symmetry
//!    default) each C is first replaced by the orthogonal involution nearest it, as a
//!    reflection's is. Refinement can collapse a map towards the identity on part of the shape
//!    (undistorted, so cheap to the score): maps leaving over a third of the vertices in place
//!    rank after all others ([`MAX_STILL_FRACTION`]), and below that each fraction left in
//!    place beyond a plane's ([`PLANE_FRACTION`]) counts against the map ([`STILL_WEIGHT`]);
//!    patterns whose first map leaves over a third of the sampled vertices in place are not
//!    refined ([`MAX_STILL_START`]).
//! 4. With [`SearchOptions::coarse_search`] (off by default) steps 1–3 run again on fewer
//!    eigenvectors; with [`SearchOptions::partial_search`] (8)
//!    once more on patterns that may also leave eigenvectors out of the embedding (each of
//!    φ2..φ8 +1, −1 or 0: 3^7 patterns, refined from the main search's k0): an asymmetric pose
//!    mixes eigenvectors under the symmetry (TOSCA cat10: φ4, φ5, φ6 carried onto mixtures of
//!    each other, no sign fitting them), and only the embedding without them maps right (it is
//!    skipped where the main search's map already scores at most [`PARTIAL_SEARCH_ABOVE`]). The
//!    best of the searches' maps wins — by distortion plus [`INJECTIVITY_WEIGHT`] × the
//!    fraction of vertices that are no vertex's image: on FAUST the left/right pattern is often
//!    not among those of 10 eigenvectors, and the main search's map then folds the shape onto
//!    part of itself.
//!    (The correspondence's refinement by distances to anchors is not applied: see step 3's
//!    code for why.)
//! 5. Given the mesh and [`SearchOptions::orientation`] (off by default: see
//!    [`SearchOptions::for_symmetry`]), maps that reverse its orientation, as a left/right
//!    reflection does (`crate::orientation`), are preferred: at least half of the
//!    finalists reverse it where enough candidates do, and a reversing map wins over a less
//!    distorted one that keeps the orientation (a map collapsed towards the identity, or a
//!    fold) while within `crate::refine::ORIENTATION_SLACK` of its score (also between the
//!    two searches). Shapes whose symmetry is a rotation (orientation-preserving) should be
//!    searched with `orientation: false`. The correspondence's turn of Y ([`crate::turn`]) is
//!    this search with the preference reversed: the best map that *keeps* the orientation wins
//!    whatever its score (`turn_checked`). Several preferences share one search
//!    (`mirror_and_turn_checked`: the patterns scored and the candidates looked at once, each
//!    preference keeping its own finalists).
//! 6. The winner is sharpened locally by distances to each vertex's nearest anchors, as the
//!    correspondence is (`crate::local_refine`; a local search, so a part left in place stays
//!    in place — unlike the global refinement by distances, which is not used here).

use rayon::prelude::*;

use crate::ball_area::{BallAreas, BallWeights};
use crate::control::{Cancelled, Control, Unattended};
use crate::correspondence::PATTERN_TARGETS;
use crate::distance_refine::{Pair, farthest_points};
use crate::distortion::{
    asymmetry, distortion, free_eigenvectors, pattern_groups, sample_pairs, sampled_vertices,
};
use crate::embedding::Embedding;
use crate::error::{AnalysisError, check_inputs};
use crate::local_refine::LocalRefiner;
use crate::nearest::{nearest_dense, nearest_under_patterns};
use crate::options::SymmetryOptions;
use crate::orientation::Orientation;
use crate::refine::{
    Extra, MAP_SAMPLE_FACTOR, ORIENTATION_SLACK, SearchOptions, Wanted, pick_oriented,
    refine_candidates, refine_sample,
};
use crate::stages::Stages;
use isoscope_mesh::{TriMesh, VertexAreaKind};
use isoscope_spectral::Spectrum;

/// A refined map that leaves more than this fraction of the vertices (nearly) in place has
/// collapsed towards the identity — which distorts nothing — on part of the shape; it ranks
/// after every map that does not (a reflection leaves only the vertices near its plane in place:
/// 4–10 % on BCICP TOSCA shapes; the collapsed maps seen there left 75–100 %).
pub const MAX_STILL_FRACTION: f64 = 1.0 / 3.0;

/// The fraction of vertices a reflection leaves in place, those near its plane: the BCICP
/// ground-truth maps leave 6–10 % (28 TOSCA shapes) and 6–8 % (50 FAUST shapes).
pub const PLANE_FRACTION: f64 = 0.1;

/// Below [`MAX_STILL_FRACTION`], each vertex fraction left in place beyond [`PLANE_FRACTION`]
/// adds this much to a refined map's score: a map that keeps a limb in place instead of
/// reflecting it distorts D_g less where the pose is asymmetric (TOSCA cat10: 0.082 with 33 %
/// in place against the reflection's 0.137 with 15 %; horse7 0.066 with 27 % against 0.095
/// with 21 %), while a right map can leave a fair part in place before the final local
/// refinement (cat7: 28 %, 0.055 against the next map's 0.337). Chosen on those three shapes.
pub const STILL_WEIGHT: f64 = 1.0;

/// A sign pattern whose first, unrefined map leaves more than this fraction of the sampled
/// vertices in place is not refined (looser than [`MAX_STILL_FRACTION`]: unrefined maps are
/// coarse, and the right pattern of cat10 leaves 22 %).
pub const MAX_STILL_START: f64 = 1.0 / 3.0;

/// Between the searches' maps (main, coarse, partial), the score is the distortion plus this weight
/// times the fraction of vertices that are nobody's image: a symmetry is a bijection, and the
/// wrong maps of the main search on FAUST fold the shape onto part of itself (23–34 % of the
/// vertices are images, against 36–52 % for the right maps), distorting less than the coarse
/// search's right but less precise maps. Chosen on the BCICP data (28 TOSCA and 50 FAUST shapes:
/// 0.2 left four FAUST folds, 0.4 lost TOSCA cat4).
pub const INJECTIVITY_WEIGHT: f64 = 0.3;

/// The partial search (step 4) runs only where no earlier search's map scores at most this
/// (distortion plus the ball areas' mismatch): it is there for asymmetric poses, whose
/// symmetry no sign pattern of the main search fits. On the tuning half the 15 shapes whose
/// main-search map scored 0.025–0.035 (14 FAUST, horse5) got a map scoring within 0.2 % of
/// it from the partial search, at 0.6–1.1 s a shape; the next lowest scored 0.044.
pub const PARTIAL_SEARCH_ABOVE: f64 = 0.04;

/// The fraction of vertices that are the image of some vertex under `map`.
pub(crate) fn distinct_fraction(map: &[u32]) -> f64 {
    let mut hit = vec![false; map.len()];
    for &q in map {
        if let Some(h) = hit.get_mut(q as usize) {
            *h = true;
        }
    }
    hit.iter().filter(|&&h| h).count() as f64 / map.len().max(1) as f64
}

/// Vertices moved by less than this fraction of the mean geodesic distance count as in place.
const STILL_DISTANCE: f64 = 0.05;

/// The fraction of the moves (vertex, image) shorter than [`STILL_DISTANCE`] × `mean_distance`.
fn still_fraction(
    d: &[f32],
    n: usize,
    moves: impl ExactSizeIterator<Item = (usize, usize)>,
    mean_distance: f64,
) -> f64 {
    let limit = (STILL_DISTANCE * mean_distance) as f32;
    let count = moves.len();
    let still = moves.filter(|&(p, s)| d[p * n + s] < limit).count();
    still as f64 / count.max(1) as f64
}

/// The fraction of the vertices a self-map of the n × n distance matrix `d` leaves (nearly) in
/// place (moved by less than [`STILL_DISTANCE`] × the mean distance, on a sample of pairs).
pub(crate) fn still_share(d: &[f32], n: usize, map: &[u32]) -> f64 {
    let pairs = sample_pairs(n, 400);
    let mean = pairs.iter().map(|&(p, q)| d[p * n + q] as f64).sum::<f64>() / pairs.len() as f64;
    still_fraction(d, n, moves(map), mean)
}

/// The moves (p, map[p]) of every vertex.
fn moves(map: &[u32]) -> impl ExactSizeIterator<Item = (usize, usize)> + '_ {
    map.iter().enumerate().map(|(p, &s)| (p, s as usize))
}

/// A found symmetry.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SymmetryMap {
    /// `map[p]`: the vertex symmetric to p.
    pub map: Vec<u32>,
    /// The sign pattern chosen, on the first k0 eigenvectors of the search that won (the main
    /// search's `k0`, the coarse or the partial search's; 0: left out of the embedding).
    pub signs: Vec<f64>,
    /// Asymmetry of the value distribution of each of the `k0` eigenvectors (step 1).
    pub asymmetry: Vec<f64>,
    /// Geodesic distortion of the final map on the sample, relative to the mean distance.
    pub distortion: f64,
    /// Per vertex: the paper's measure (eq. symm, read with |Φ^k|, see docs/METHOD.md)
    /// |Σ_{k≤k0} |Φ^k(p)| − Σ_{k≤k0} |Φ^k(s(p))||.
    pub measure: Vec<f64>,
    /// ε: the 95th percentile of `measure` (pairs beyond it are the least symmetric 5 %).
    pub epsilon: f64,
}

/// The intrinsic symmetry of a shape from its distance matrix `d` (n × n, row-major), the
/// spectrum of it (of the raw kernel, |λ| descending) and, for the orientation test, its mesh.
pub fn symmetry_map(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SymmetryOptions,
) -> Result<SymmetryMap, AnalysisError> {
    symmetry_map_with(d, spectrum, surface, options, &Unattended)
}

/// [`symmetry_map`] reporting each search to `control` and stopping between them when it asks.
pub fn symmetry_map_with(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SymmetryOptions,
    control: &dyn Control,
) -> Result<SymmetryMap, AnalysisError> {
    check_inputs("the shape", d, spectrum, surface, None)?;
    Ok(symmetry_checked(
        d,
        spectrum,
        surface,
        options.search(),
        control,
    )?)
}

/// [`symmetry_map_with`] on inputs checked already.
pub(crate) fn symmetry_checked(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SearchOptions,
    control: &dyn Control,
) -> Result<SymmetryMap, Cancelled> {
    symmetry_knowing(d, spectrum, surface, options, Known::default(), control)
}

/// [`symmetry_checked`] with what the caller has computed for the shape already (the same map).
pub(crate) fn symmetry_knowing(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SearchOptions,
    known: Known<'_>,
    control: &dyn Control,
) -> Result<SymmetryMap, Cancelled> {
    let preference = Preference::Reverse;
    self_map_checked(d, spectrum, surface, options, preference, known, control)
}

/// The shape's best self-map other than the identity that *keeps* its orientation — a rotation,
/// such as a human body turned around (limbs on their twins, front to back) — by the symmetry
/// search with the orientation preference reversed ([`SearchOptions::orientation`] must be on
/// and the mesh given, else it is the plain symmetry search).
pub(crate) fn turn_checked(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SearchOptions,
    control: &dyn Control,
) -> Result<SymmetryMap, Cancelled> {
    let known = Known::default();
    self_map_checked(
        d,
        spectrum,
        surface,
        options,
        Preference::Keep,
        known,
        control,
    )
}

/// The symmetry search for one preference, applied where [`SearchOptions::orientation`] is on.
fn self_map_checked(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SearchOptions,
    preference: Preference,
    known: Known<'_>,
    control: &dyn Control,
) -> Result<SymmetryMap, Cancelled> {
    let preference = options.orientation.then_some(preference);
    let mut maps = self_maps_checked(d, spectrum, surface, options, &[preference], known, control)?;
    Ok(maps.pop().expect("one preference"))
}

/// The shape's symmetry as the orientation repair composes with it
/// ([`SearchOptions::for_mirror`], no orientation preference) and its turn
/// ([`SearchOptions::for_turn`]) from one search: the two score the same sign patterns and look
/// at the same candidates, and differ only in the finalists they keep and the map they pick.
/// The same maps as [`symmetry_checked`] and [`turn_checked`] with those options.
pub(crate) fn mirror_and_turn_checked(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    known: Known<'_>,
    control: &dyn Control,
) -> Result<(SymmetryMap, SymmetryMap), Cancelled> {
    let preferences = [None, Some(Preference::Keep)];
    let options = SearchOptions::for_mirror();
    let mut maps = self_maps_checked(d, spectrum, surface, options, &preferences, known, control)?;
    let turn = maps.pop().expect("two preferences");
    let mirror = maps.pop().expect("two preferences");
    Ok((mirror, turn))
}

/// What a caller has computed for the shape already, that a self-map search would compute the
/// same again: its geodesic ball areas (from the mesh's barycentric vertex areas) and each
/// vertex's nearest vertices for the local refinement ([`LocalRefiner::around`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Known<'a> {
    /// The shape's ball areas.
    pub(crate) balls: Option<&'a BallAreas>,
    /// The nearest-vertex lists of a local refiner into the shape.
    pub(crate) around: Option<&'a [u32]>,
}

/// Which orientation a self-map search prefers, given the mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Preference {
    /// Maps that reverse it, as a reflection does; one that does not wins only beyond
    /// [`ORIENTATION_SLACK`].
    Reverse,
    /// Maps that keep it (a turn), whatever their score.
    Keep,
}

/// A self-map search's orientation test and tie-break for one preference (None: no preference).
struct Oriented<'a> {
    /// The preference.
    preference: Option<Preference>,
    /// The shape's orientation (None: no mesh, or no preference in the search).
    orientation: Option<&'a Orientation<'a>>,
}

impl Oriented<'_> {
    /// Whether `map` has the orientation wanted (every map where there is no preference).
    fn has(&self, map: &[u32]) -> bool {
        match (self.preference, self.orientation) {
            (Some(p), Some(o)) => o.reverses(map) == (p == Preference::Reverse),
            _ => true,
        }
    }

    /// The slack of [`pick_oriented`]: a reflection wins within it, a turn whatever its score.
    fn slack(&self) -> Option<f64> {
        (self.preference != Some(Preference::Keep)).then_some(ORIENTATION_SLACK)
    }
}

/// The symmetry search, once for each orientation preference given: the sign patterns are
/// scored and the candidates looked at once, each preference keeps its own finalists and picks
/// its map. One map per preference, in their order.
fn self_maps_checked(
    d: &[f32],
    spectrum: &Spectrum,
    surface: Option<&TriMesh>,
    options: SearchOptions,
    preferences: &[Option<Preference>],
    known: Known<'_>,
    control: &dyn Control,
) -> Result<Vec<SymmetryMap>, Cancelled> {
    let n = spectrum.n;
    let orientation = surface
        .filter(|_| preferences.iter().any(Option::is_some))
        .map(|s| Orientation::new(s, s));
    let oriented: Vec<Oriented<'_>> = preferences
        .iter()
        .map(|&preference| Oriented {
            preference,
            orientation: orientation.as_ref().filter(|_| preference.is_some()),
        })
        .collect();
    assert_eq!(d.len(), n * n, "distance matrix and spectrum disagree");
    // Local geometry (crate::ball_area) where the mesh gives the vertex areas and the scale.
    let own_balls;
    let wanted = surface.filter(|_| options.balls != BallWeights::OFF);
    let balls: Option<&BallAreas> = match (wanted, known.balls) {
        (None, _) => None,
        (Some(_), Some(b)) => Some(b),
        (Some(s), None) => {
            own_balls = BallAreas::new(d, n, &s.vertex_areas(VertexAreaKind::Barycentric));
            Some(&own_balls)
        }
    };
    let beta = options.balls.coordinates / (n as f64).sqrt();
    let extra_emb = balls.map(|b| b.weighted(beta));
    let extra: Extra<'_> = extra_emb.as_ref().filter(|_| beta > 0.0).map(|e| (e, e));
    let balls = balls.map(|b| (b, options.balls.score));
    let k0 = options.k0.min(spectrum.k()).max(1);
    let asym: Vec<f64> = (0..k0).map(|j| asymmetry(spectrum.vector(j))).collect();
    // The main search, and the coarse and partial ones where asked: the best result wins (ties:
    // the earlier search).
    let main_k0 = options.k0.min(spectrum.k()).max(1);
    let mut searches: Vec<Search> = options
        .searches(spectrum.k())
        .into_iter()
        .map(|(k, free)| Search {
            k,
            free,
            partial: false,
            refine_from: k,
        })
        .collect();
    if let Some(k) = options.partial_search {
        let k = k.min(spectrum.k()).max(1);
        searches.push(Search {
            k,
            free: k - 1,
            partial: true,
            refine_from: main_k0.max(k),
        });
    }
    // Each search and the refinement timed (logged at debug level) and open to cancelling.
    let mut stages = Stages::default();
    // results[search][preference]: (score, signs, map).
    let mut results: Vec<Vec<SearchResult>> = Vec::new();
    for search in searches {
        if search.partial && !partial_search_needed(&results, &oriented[0]) {
            tracing::debug!(k0 = search.k, "partial search not needed");
            continue;
        }
        tracing::debug!(k0 = search.k, partial = search.partial, "symmetry search");
        results.push(stages.step(control, "symmetry search", || {
            sign_search(d, spectrum, options, search, (&oriented, extra, balls))
        })?);
    }
    let single = results.len() == 1;
    let choose = |r: &SearchResult| {
        if single {
            r.0
        } else {
            r.0 + INJECTIVITY_WEIGHT * (1.0 - distinct_fraction(&r.2))
        }
    };
    // Each preference's pick among the searches, sharpened locally as the correspondence is
    // (crate::local_refine; unchanged with 0 anchors) — once for a map two preferences share.
    let mut sharpened: Vec<(Vec<u32>, Vec<u32>)> = Vec::new();
    let mut refiner: Option<LocalRefiner<'_>> = None;
    let mut maps = Vec::with_capacity(preferences.len());
    for (w, oriented) in oriented.iter().enumerate() {
        for r in &results {
            let r = &r[w];
            tracing::debug!(score = r.0, distinct = distinct_fraction(&r.2), signs = ?r.1, "search");
        }
        let (_, (_, signs, map)) = pick_oriented(
            results
                .iter()
                .map(|r| (choose(&r[w]), oriented.has(&r[w].2), r[w].clone()))
                .collect(),
            oriented.slack(),
        )
        .expect("at least the main search");
        let map = match sharpened.iter().find(|(raw, _)| *raw == map) {
            Some((_, done)) => done.clone(),
            None => {
                let done = stages.step(control, "local refinement", || {
                    refiner
                        .get_or_insert_with(|| {
                            LocalRefiner::sharing(Pair::of_self(d, n), options.local, known.around)
                        })
                        .refine(map.clone(), options.local.tethered)
                })?;
                sharpened.push((map, done.clone()));
                done
            }
        };
        maps.push(finished(d, spectrum, options, (k0, &asym), signs, map));
    }
    Ok(maps)
}

/// Whether the partial search is still needed after `results` (results[search][preference]):
/// no search's map for the first preference has its orientation and scores at most
/// [`PARTIAL_SEARCH_ABOVE`].
fn partial_search_needed(results: &[Vec<SearchResult>], first: &Oriented<'_>) -> bool {
    !results
        .iter()
        .any(|r| r[0].0 <= PARTIAL_SEARCH_ABOVE && first.has(&r[0].2))
}

/// One search's result for one preference: (score, signs, map).
type SearchResult = (f64, Vec<f64>, Vec<u32>);

/// A self-map's measures around its map: distortion, the paper's per-vertex measure and ε.
fn finished(
    d: &[f32],
    spectrum: &Spectrum,
    options: SearchOptions,
    (k0, asym): (usize, &[f64]),
    signs: Vec<f64>,
    map: Vec<u32>,
) -> SymmetryMap {
    let n = spectrum.n;
    // The final map's distortion alone (the searches' scores add penalties and ball mismatch).
    let map_pairs = sample_pairs(n, MAP_SAMPLE_FACTOR * options.sample_pairs.max(1));
    let final_distortion = distortion(d, n, d, n, &map_pairs, |p| map[p] as usize);
    let sums: Vec<f64> = (0..n)
        .map(|p| (0..k0).map(|j| spectrum.vector(j)[p].abs()).sum())
        .collect();
    let measure: Vec<f64> = (0..n)
        .map(|p| (sums[p] - sums[map[p] as usize]).abs())
        .collect();
    let mut sorted = measure.clone();
    sorted.sort_by(f64::total_cmp);
    let epsilon = sorted[((sorted.len() as f64 * 0.95) as usize).min(sorted.len() - 1)];
    tracing::debug!(
        ?signs,
        distortion = final_distortion,
        epsilon,
        "symmetry map"
    );
    SymmetryMap {
        map,
        signs,
        asymmetry: asym.to_vec(),
        distortion: final_distortion,
        measure,
        epsilon,
    }
}

/// One sign search's patterns and where their refinement starts.
#[derive(Debug, Clone, Copy)]
struct Search {
    /// The patterns are on the first `k` eigenvectors.
    k: usize,
    /// How many of them are free (smallest asymmetry first; never the Perron vector).
    free: usize,
    /// Free eigenvectors may also be left out of the embedding (3^free patterns, not 2^free).
    partial: bool,
    /// The basis size of the first refinement round.
    refine_from: usize,
}

/// One sign search, refined: (score, signs, map), the score being the distortion plus the
/// penalty for vertices left in place (1 for a collapsed map) and the ball-area mismatch.
fn sign_search(
    d: &[f32],
    spectrum: &Spectrum,
    options: SearchOptions,
    search: Search,
    (oriented, extra, balls): (&[Oriented<'_>], Extra<'_>, Option<(&BallAreas, f64)>),
) -> Vec<SearchResult> {
    let (k0, free_count) = (search.k, search.free);
    let n = spectrum.n;
    let local = |map: &dyn Fn(usize) -> usize, vertices: &mut dyn Iterator<Item = usize>| {
        balls.map_or(0.0, |(b, w)| w * b.mismatch(b, vertices, map))
    };
    let asym: Vec<f64> = (0..k0).map(|j| asymmetry(spectrum.vector(j))).collect();
    // The eigenvectors free to flip: smallest asymmetry first, never the Perron vector.
    let free = free_eigenvectors(&asym, free_count);
    let emb = Embedding::from_spectrum(spectrum, k0);
    let pairs = sample_pairs(n, options.sample_pairs.max(1));
    // Whole maps are cheap to score: a larger sample separates close finalists.
    let map_pairs = sample_pairs(n, MAP_SAMPLE_FACTOR * options.sample_pairs.max(1));
    // The sampled vertices, as a small embedding to map.
    let sampled = sampled_vertices(&pairs);
    let sub = emb.subset(&sampled);
    let index_of = |p: usize| sampled.binary_search(&p).expect("sampled vertex");
    let mean_distance =
        pairs.iter().map(|&(p, q)| d[p * n + q] as f64).sum::<f64>() / pairs.len() as f64;
    // An eigenvector left out (sign 0) is zero in the targets as in the queries.
    let kept = |signs: &[f64]| emb.flipped(&signs.iter().map(|s| s.abs()).collect::<Vec<_>>());
    let sample = options.involution.then(|| refine_sample(n)).flatten();
    let mut scored: Vec<(f64, Vec<f64>)> = Vec::new();
    // A pattern's images are looked up among the shape's PATTERN_TARGETS farthest points (a
    // coarse filter, as in the correspondence).
    let spot_ids = farthest_points(d, n, PATTERN_TARGETS);
    for (keep, patterns) in pattern_groups(k0, &free, search.partial) {
        let spots = emb.flipped(&keep).subset(&spot_ids);
        let found = nearest_under_patterns(&sub, &spots, &patterns);
        // Each pattern scored on its own (in parallel, kept in pattern order).
        let group: Vec<Option<(f64, Vec<f64>)>> = patterns
            .into_par_iter()
            .zip(found)
            .map(|(signs, found)| {
                let image: Vec<u32> = found
                    .into_iter()
                    .map(|i| spot_ids[i as usize] as u32)
                    .collect();
                // A symmetry worth the name moves points: the identity and maps near it (each
                // point to a neighbour) have tiny distortion too, so require a mean displacement
                // of at least a tenth of the mean distance; nor may it leave much of the shape in
                // place.
                let sampled_moves = || sampled.iter().zip(&image).map(|(&p, &s)| (p, s as usize));
                let moved = sampled_moves()
                    .map(|(p, s)| d[p * n + s] as f64)
                    .sum::<f64>()
                    / sampled.len() as f64;
                if moved < 0.1 * mean_distance
                    || still_fraction(d, n, sampled_moves(), mean_distance) > MAX_STILL_START
                {
                    return None;
                }
                let at = |p: usize| image[index_of(p)] as usize;
                let score =
                    distortion(d, n, d, n, &pairs, at) + local(&at, &mut sampled.iter().copied());
                Some((score, signs))
            })
            .collect();
        scored.extend(group.into_iter().flatten());
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    if scored.is_empty() {
        scored.push((f64::INFINITY, vec![1.0; k0]));
    }
    for (sc, signs) in scored.iter().take(options.candidates.max(1)) {
        tracing::trace!(score = sc, ?signs, "candidate");
    }
    // Each preference's test, where it has one.
    let has: Vec<_> = oriented
        .iter()
        .map(|o| move |map: &[u32]| o.has(map))
        .collect();
    let wanted: Vec<Wanted<'_>> = oriented
        .iter()
        .zip(&has)
        .map(|(o, h)| o.orientation.map(|_| h as &(dyn Fn(&[u32]) -> bool + Sync)))
        .collect();
    let each = refine_candidates(
        spectrum,
        spectrum,
        scored
            .into_iter()
            .take(options.candidates.max(1))
            .map(|(_, signs)| signs),
        // With the involution the refinement reads the first map only on its sample (C is
        // fitted there): the other vertices need no image.
        |signs| match &sample {
            Some(ids) => {
                let mut map = vec![0u32; n];
                let found = nearest_dense(&emb.flipped(signs).subset(ids), &kept(signs));
                ids.iter().zip(found).for_each(|(&p, q)| map[p] = q);
                map
            }
            None => nearest_dense(&emb.flipped(signs), &kept(signs)),
        },
        (search.refine_from, options.rounds, options.finalists),
        // No refinement by distances to anchors here: on a self-map a part left in place is as
        // consistent as the mirrored rest, and it made the maps worse (BCICP TOSCA centaur3
        // 0.014 → 0.251, horse0 0.015 → 0.250; with the maps' still vertices kept out of the
        // anchors, 28 shapes 0.110 → 0.116).
        |map| map,
        |map| {
            let still = still_fraction(d, n, moves(map), mean_distance);
            let penalty = if still > MAX_STILL_FRACTION {
                1.0
            } else {
                STILL_WEIGHT * (still - PLANE_FRACTION).max(0.0)
            };
            distortion(d, n, d, n, &map_pairs, |p| map[p] as usize)
                + penalty
                + local(&|p| map[p] as usize, &mut (0..n))
        },
        (&wanted, extra, options.involution, &[]),
    );
    each.into_iter()
        .zip(oriented)
        .map(|(finished, o)| {
            for (sc, _, (signs, map)) in &finished {
                tracing::trace!(
                    score = sc,
                    still = still_fraction(d, n, moves(map), mean_distance),
                    ?signs,
                    "finalist"
                );
            }
            let (score, (signs, map)) =
                pick_oriented(finished, o.slack()).expect("at least one sign pattern");
            (score, signs, map)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{Oriented, PARTIAL_SEARCH_ABOVE, Preference, SearchResult, partial_search_needed};
    use crate::orientation::Orientation;
    use isoscope_mesh::shapes;

    #[test]
    fn the_partial_search_runs_only_where_no_map_with_the_orientation_wanted_fits() {
        let s = shapes::creature_with_vertices(500, 0.0);
        let orientation = Orientation::new(&s.mesh, &s.mesh);
        let identity: Vec<u32> = (0..s.mesh.positions.len() as u32).collect();
        let with = |score: f64, map: &[u32]| -> Vec<SearchResult> {
            vec![(score, vec![1.0], map.to_vec())]
        };
        let result = |score: f64| with(score, &identity);
        let any = Oriented {
            preference: None,
            orientation: None,
        };
        let low = PARTIAL_SEARCH_ABOVE * 0.75;
        assert!(partial_search_needed(&[], &any));
        assert!(!partial_search_needed(&[result(low)], &any));
        assert!(!partial_search_needed(&[result(1.0), result(low)], &any));
        assert!(partial_search_needed(
            &[result(PARTIAL_SEARCH_ABOVE * 1.25)],
            &any
        ));
        // The identity keeps the orientation, the mirror reverses it: each fits one preference.
        let reverse = Oriented {
            preference: Some(Preference::Reverse),
            orientation: Some(&orientation),
        };
        let keep = Oriented {
            preference: Some(Preference::Keep),
            orientation: Some(&orientation),
        };
        assert!(partial_search_needed(&[result(low)], &reverse));
        assert!(!partial_search_needed(&[result(low)], &keep));
        assert!(!partial_search_needed(&[with(low, &s.symmetry)], &reverse));
        assert!(partial_search_needed(&[with(low, &s.symmetry)], &keep));
    }
}
