//! Refinement of a vertex map between two shapes through their eigenbases.

use isoscope_spectral::Spectrum;

use crate::balance::BalanceOptions;
use crate::ball_area::BallWeights;
use crate::coverage::CoverageOptions;
use crate::distance_refine::DistanceRefineOptions;
use crate::embedding::Embedding;
use crate::least_squares::least_squares;
use crate::local_refine::LocalRefineOptions;
use crate::nearest::nearest_dense;
use crate::zoomout::ZoomOutOptions;
use rayon::prelude::*;

/// The first `k` eigenvectors of `spectrum`, unscaled, as an n × k embedding.
fn basis(spectrum: &Spectrum, k: usize) -> Embedding {
    let n = spectrum.n;
    Embedding {
        n,
        k,
        coords: (0..n)
            .flat_map(|p| (0..k).map(move |j| spectrum.vector(j)[p]))
            .collect(),
    }
}

/// Functional-map refinement (as in ZoomOut) of a map from X to Y in the unscaled eigenbases:
/// C = Φ_Xᵀ Φ_Y\[s\] (the least-squares k × k matrix with Φ_X C ≈ Φ_Y∘s, Φ_X having orthonormal
/// columns), then s(p) = the vertex of Y nearest Φ_X(p) C; `rounds` times for each k from `k0`
/// up to the smaller spectrum's size, in steps of 2. C may rotate within nearly repeated
/// eigenvalues' subspaces, which sign patterns alone cannot. With `extra`, each vertex's
/// descriptors join its coordinates in the nearest-neighbour step.
pub fn refine_map(
    x: &Spectrum,
    y: &Spectrum,
    map: Vec<u32>,
    k0: usize,
    rounds: usize,
    extra: Extra<'_>,
) -> Vec<u32> {
    refine_map_to(x, y, map, (k0, usize::MAX), rounds, extra, false)
}

/// C replaced by the orthogonal involution nearest its symmetric part (eigenvalues of
/// (C + Cᵀ)/2 set to their signs): a self-map that is an order-2 symmetry (a reflection) has
/// such a C, and between the ±1 directions a refined self-map drifts towards the identity
/// (BCICP TOSCA cat9: 0.118 → 0.071 mean error with the projection, in a prototype).
fn nearest_involution(c: &mut [f64], k: usize) {
    let s = faer::Mat::<f64>::from_fn(k, k, |i, j| 0.5 * (c[i * k + j] + c[j * k + i]));
    let Ok(eig) = s.self_adjoint_eigen(faer::Side::Lower) else {
        return;
    };
    let (u, w) = (eig.U(), eig.S().column_vector());
    for i in 0..k {
        for j in 0..k {
            c[i * k + j] = (0..k)
                .map(|l| u[(i, l)] * u[(j, l)] * if w[l] < 0.0 { -1.0 } else { 1.0 })
                .sum();
        }
    }
}

/// Per-vertex descriptors of both shapes (X's, Y's), already weighted, that a map should
/// preserve beside the eigenbasis: appended to its coordinates in the nearest-neighbour step of
/// [`refine_map`] (None: the eigenbasis alone).
pub type Extra<'a> = Option<(&'a Embedding, &'a Embedding)>;

/// [`refine_map`] with the basis growing only from `k0` up to `k_end` (a cheap look at a
/// hypothesis); with `involution`, a self-map's C is projected onto the nearest orthogonal
/// involution before each nearest-neighbour step (symmetry maps), and the steps before the last
/// map only [`REFINE_SAMPLE`] vertices.
pub fn refine_map_to(
    x: &Spectrum,
    y: &Spectrum,
    mut map: Vec<u32>,
    (k0, k_end): (usize, usize),
    rounds: usize,
    extra: Extra<'_>,
    involution: bool,
) -> Vec<u32> {
    let kmax = x.k().min(y.k()).min(k_end);
    let mut k = k0.min(kmax).max(1);
    // A self-map's steps before the last only carry C on to the next basis size: they map a
    // sample of the vertices (evenly spread over the vertex order) and C is fitted to it
    // (tuning half: the symmetry maps as they were at half the time; in the correspondence the
    // same cost FAUST a flip, 0.033 → 0.045, so a map between two shapes maps every vertex).
    let sample = involution.then(|| refine_sample(x.n)).flatten();
    loop {
        let bx = basis(x, k);
        let by = basis(y, k);
        let by_joined = extra.map(|(_, ey)| by.joined(ey));
        for round in 0..rounds {
            let last = k >= kmax && round + 1 == rounds;
            let mut c = match &sample {
                Some(s) => fitted_on(&bx, &by, &map, s),
                None => {
                    let mut c = vec![0.0f64; k * k];
                    for p in 0..x.n {
                        let u = bx.point(p);
                        let v = by.point(map[p] as usize);
                        for i in 0..k {
                            for j in 0..k {
                                c[i * k + j] += u[i] * v[j];
                            }
                        }
                    }
                    c
                }
            };
            if involution {
                nearest_involution(&mut c, k);
            }
            // The vertices mapped this round: the sample's, or every vertex in the last one.
            let mapped = sample.as_deref().filter(|_| !last);
            let moved = match mapped {
                Some(s) => bx.subset(s).transformed(&c),
                None => bx.transformed(&c),
            };
            let images = match (extra, &by_joined) {
                (Some((ex, _)), Some(target)) => match mapped {
                    Some(s) => nearest_dense(&moved.joined(&ex.subset(s)), target),
                    None => nearest_dense(&moved.joined(ex), target),
                },
                _ => nearest_dense(&moved, &by),
            };
            match mapped {
                Some(s) => s.iter().zip(images).for_each(|(&p, q)| map[p] = q),
                None => map = images,
            }
        }
        if k >= kmax {
            return map;
        }
        k = (k + 2).min(kmax);
    }
}

/// Vertices of X whose images fit C in the steps of [`refine_map_to`] before its last.
pub const REFINE_SAMPLE: usize = 1000;

/// The vertices a self-map's refinement fits C to ([`refine_map_to`] with `involution`), every
/// (n / [`REFINE_SAMPLE`])-th; None where n is too small to sample (all of them).
pub fn refine_sample(n: usize) -> Option<Vec<usize>> {
    (n > 2 * REFINE_SAMPLE).then(|| (0..REFINE_SAMPLE).map(|i| i * n / REFINE_SAMPLE).collect())
}

/// The least-squares C with Φ_X\[S\] C ≈ Φ_Y\[map\[S\]\] on the vertices S of `sample`.
fn fitted_on(bx: &Embedding, by: &Embedding, map: &[u32], sample: &[usize]) -> Vec<f64> {
    let k = bx.k;
    let a = faer::Mat::<f64>::from_fn(sample.len(), k, |r, j| bx.point(sample[r])[j]);
    let b = faer::Mat::<f64>::from_fn(sample.len(), k, |r, j| by.point(map[sample[r]] as usize)[j]);
    let c = least_squares(&a, &b, None);
    (0..k * k).map(|ij| c[(ij / k, ij % k)]).collect()
}

/// Settings of the sign-pattern searches (symmetry and correspondence).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchOptions {
    /// Eigenvectors of the sign search (the paper's k0 ≤ 20).
    pub k0: usize,
    /// How many of them take both signs (2^free patterns are scored).
    pub free: usize,
    /// Vertex pairs sampled to score a pattern.
    pub sample_pairs: usize,
    /// Refinement rounds per basis size (correspondence 1, symmetry 2).
    pub rounds: usize,
    /// Patterns (best first by their initial distortion) given a first refinement round
    /// (correspondence 16: with 8, a body turned around could fill every place the right map
    /// needed — tuning half, FAUST 32 pairs 0.047 → 0.033 mean error with flips counted, 1 → 0
    /// flips; TOSCA 83 pairs 0.051 → 0.050 — for 0.5–1 s a pair).
    pub candidates: usize,
    /// The best of those refined to the end (functional maps, then distances to anchors); the
    /// least distorted result wins.
    pub finalists: usize,
    /// A second sign search on fewer eigenvectors, (k0, free), beside the main one; the better
    /// of the two results wins (correspondence: the less distorted; symmetry: see
    /// [`crate::symmetry::INJECTIVITY_WEIGHT`]). Off by default for both: for correspondence,
    /// with the orientation decided after the search it did not change the tuning half's worst
    /// cat pairs and doubled the search's time; for symmetry maps, since the partial search, (6,
    /// 5) changed none of the tuning half's 44 maps by more than 0.002 and took 27 % of the time
    /// (docs/METHOD.md).
    pub coarse_search: Option<(usize, usize)>,
    /// Symmetry maps only: a third search whose patterns are on this many eigenvectors, each
    /// but the Perron vector +1, −1 or left out of the embedding (3^(k − 1) patterns), refined
    /// from the main search's `k0` (see [`crate::symmetry`] step 4). None: not run.
    pub partial_search: Option<usize>,
    /// Symmetry maps only: refine them as order-2 symmetries, each C projected onto the nearest
    /// orthogonal involution (on in [`SearchOptions::for_symmetry`]).
    pub involution: bool,
    /// Where the meshes are given, repair the patches of a correspondence that reverse the
    /// orientation (`crate::correspondence` step 5, `crate::mirror`), and prefer symmetry maps that reverse it
    /// as a reflection does ([`crate::symmetry`] step 5; off in [`SearchOptions::for_symmetry`]).
    pub orientation: bool,
    /// The correspondence's last step: refinement by geodesic distances to anchors
    /// ([`crate::distance_refine`]); symmetry maps do without it (see `symmetry.rs`).
    pub distances: DistanceRefineOptions,
    /// Correspondence only: the parts of Y it leaves uncovered filled where X's vertices fit
    /// there better ([`crate::coverage`], step 7 of `crate::correspondence`).
    pub coverage: CoverageOptions,
    /// The last step of both: local refinement by distances to each vertex's nearest anchors
    /// (`crate::local_refine`).
    pub local: LocalRefineOptions,
    /// Correspondence only: the balanced refinement after the coverage
    /// ([`crate::balance`], step 8 of `crate::correspondence`).
    pub balance: BalanceOptions,
    /// Correspondence only, with the meshes: ZoomOut in their Laplace–Beltrami eigenbases, the
    /// last step ([`crate::zoomout`], step 9 of `crate::correspondence`).
    pub zoomout: ZoomOutOptions,
    /// Correspondence only: the search run from Y to X as well, its best map inverted and
    /// sharpened beside the finalists (step 3 of `crate::correspondence`). On: on the tuning
    /// half it mended both halves' last flips (TOSCA cat1 → cat10 0.307 → 0.031, FAUST
    /// tr_reg_009 → 015 0.533 → 0.034) and TOSCA 83 pairs went 0.0359 → 0.0329, FAUST 96 pairs
    /// 0.0302 → 0.0259 (six and seven pairs better by over 0.002, five and three worse, the worst
    /// tr_reg_014 → 019 0.025 → 0.191), for 0.4–0.5 s a 5k pair.
    pub reverse: bool,
    /// The reverse search's candidates refined to the end before its best is inverted. 1: on
    /// the tuning half, 2 / 1 gave TOSCA 83 pairs 0.0329 / 0.0326 and FAUST 96 pairs 0.0259 /
    /// 0.0254 (no flips either way), one finalist's refinement less (fewer candidates, 8 or 4
    /// with one finalist, flipped a FAUST pair: 0.0305 / 0.0308).
    pub reverse_finalists: usize,
    /// Local geometry, the vertices' geodesic ball areas ([`crate::ball_area`]), in the scores
    /// and the functional-map refinement (symmetry maps: only where the mesh is given).
    pub balls: BallWeights,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            k0: 10,
            free: 8,
            sample_pairs: 400,
            rounds: 1,
            candidates: 16,
            finalists: 2,
            coarse_search: None,
            partial_search: None,
            involution: false,
            orientation: true,
            distances: DistanceRefineOptions::default(),
            coverage: CoverageOptions::default(),
            local: LocalRefineOptions::default(),
            balance: BalanceOptions::default(),
            zoomout: ZoomOutOptions::default(),
            reverse: true,
            reverse_finalists: 1,
            balls: BallWeights::default(),
        }
    }
}

impl SearchOptions {
    /// The (k0, free) of each sign search with `k` eigenpairs available: the main one and,
    /// where it differs, the coarse one.
    pub fn searches(&self, k: usize) -> Vec<(usize, usize)> {
        let main = (self.k0.min(k).max(1), self.free);
        let mut searches = vec![main];
        if let Some((k0, free)) = self.coarse_search {
            let coarse = (k0.min(k).max(1), free);
            if coarse != main {
                searches.push(coarse);
            }
        }
        searches
    }

    /// The symmetry search's defaults: 16 candidates as the correspondence, 8 finalists, and a
    /// coarse second search on 6 eigenvectors, 5 free. A symmetry map is one
    /// search per shape, and its right sign pattern is more often outside the first few (BCICP
    /// TOSCA, 28 shapes: mean error 0.110 with 8 and 4, 0.092 with 16 and 8) or not among the
    /// patterns of 10 eigenvectors at all (FAUST: 12 of 50 shapes at 0.47–0.55; the 6-eigenvector
    /// search finds them, and the distortion picks the right result).
    /// The orientation preference is off: with it (slack 1.5) the BCICP TOSCA symmetry maps got
    /// worse (24 shapes 0.077 → 0.144: four cats went to wrong reversing maps at 0.53–0.61, a
    /// quadruped's front/back reflection reverses the orientation too).
    /// The partial search on 8 eigenvectors finds the reflections of shapes whose pose mixes
    /// eigenvectors under the symmetry, which no sign pattern maps right (TOSCA cat9, cat10).
    pub fn for_symmetry() -> Self {
        SearchOptions {
            candidates: 16,
            finalists: 8,
            rounds: 2,
            coarse_search: None,
            partial_search: Some(8),
            involution: true,
            orientation: false,
            ..Default::default()
        }
    }

    /// The symmetry of Y that the correspondence's orientation repair (`crate::mirror`)
    /// composes mirrored patches with: [`SearchOptions::for_symmetry`]'s two searches with 6
    /// candidates, 2 finalists and one refinement round per basis size (a quicker search: the
    /// map is sharpened locally after the repair). The partial search stays: without it the
    /// symmetry of an asymmetric pose comes out wrong and so does the repair (tuning half, TOSCA
    /// cat0 → cat4: 0.046 with it, 0.551 without). On fewer eigenvectors than the symmetry map's
    /// 8 (tuning half, TOSCA 83 / FAUST 96 pairs, 0.0326 / 0.0254 with 8): 7 gave 0.0330 / 0.0252
    /// for about 0.1 s less where it runs, 6 broke the mirror of six cat pairs (TOSCA 0.0449, 6
    /// flips), so 8 stays with a margin.
    pub fn for_mirror() -> Self {
        SearchOptions {
            candidates: 6,
            finalists: 2,
            rounds: 1,
            ..Self::for_symmetry()
        }
    }

    /// Y's turn, each correspondence finalist turned by it joining the finalists ([`crate::turn`]):
    /// [`SearchOptions::for_mirror`]'s search preferring maps that keep the orientation.
    pub fn for_turn() -> Self {
        SearchOptions {
            orientation: true,
            ..Self::for_mirror()
        }
    }
}

/// Whole maps (the finalists) are scored on this many times `sample_pairs` vertex pairs: a sign
/// pattern's score needs a nearest-neighbour search per sampled vertex, a map's only lookups.
/// (25: on TOSCA cat0 → cat1, decimated, 400 pairs picked a finalist at 0.199 mean error,
/// 10,000 the one at 0.068.)
pub const MAP_SAMPLE_FACTOR: usize = 25;

/// A map with the orientation wanted (symmetry maps with [`SearchOptions::orientation`]:
/// reversed, [`crate::orientation`]) wins over a less distorted one without it while its
/// distortion is at most this many times the other's. (Chosen when the correspondence still
/// used it: the mirror image of a map distorted 0.98–1.07 times as much as the map on BCICP
/// TOSCA, a quadruped turned head to tail 1.1–1.4 times on the cats.)
pub const ORIENTATION_SLACK: f64 = 1.1;

/// Scores this close count as equal in [`pick_oriented`] whatever the slack: an exactly symmetric
/// shape (a procedural ellipsoid) has reflections and half-turns all at distortion ~1e-7, where a
/// factor alone would leave no room.
const TIE: f64 = 1e-6;

/// Which maps have the orientation wanted (None: no preference).
pub type Wanted<'a> = Option<&'a (dyn Fn(&[u32]) -> bool + Sync)>;

/// Penalties on candidate maps, each of which picks one more finalist in [`refine_candidates`]
/// (the candidate with the least score plus it; none: no more).
pub type Also<'a> = &'a [&'a (dyn Fn(&[u32]) -> f64 + Sync)];

/// A scored item: (score, whether it has the orientation wanted, the item).
pub type Scored<T> = (f64, bool, T);

/// A refined sign pattern: scored (signs, map).
pub type Finalist = Scored<(Vec<f64>, Vec<u32>)>;

/// A candidate looked at in [`refine_candidates`]: (score, whether it has each
/// preference's orientation, signs, map).
type Looked = (f64, Vec<bool>, Vec<f64>, Vec<u32>);

/// Of `(score, wanted, item)` triples, the best-scoring one with the orientation wanted where
/// its score is within `slack` times the best overall (or [`TIE`] of it; `None`: whatever its
/// score), else the best overall. Symmetry maps take [`ORIENTATION_SLACK`]; a turn, which must
/// keep the orientation, `None`.
pub fn pick_oriented<T>(items: Vec<Scored<T>>, slack: Option<f64>) -> Option<(f64, T)> {
    let best = items.iter().map(|i| i.0).min_by(f64::total_cmp)?;
    let within = |score: f64| slack.is_none_or(|s| score <= s * best + TIE);
    let kept = items
        .iter()
        .enumerate()
        .filter(|(_, i)| i.1 && within(i.0))
        .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
        .map(|(k, _)| k);
    let index = kept.unwrap_or_else(|| {
        items
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.0.total_cmp(&b.1.0))
            .map(|(k, _)| k)
            .expect("not empty")
    });
    items.into_iter().nth(index).map(|(s, _, t)| (s, t))
}

/// The last stage of the symmetry and correspondence searches: each sign pattern's
/// nearest-neighbour map (`first(signs)`) gets one refinement round in the k0 basis, the
/// `finalists` least distorted of those (by `score`; with a `wanted` orientation, at least half
/// of them having it where enough do) the whole [`refine_map`] and then `finish`; returns them
/// as (score, wanted, (signs, map)), to be picked from by [`pick_oriented`]. With `also`, one
/// more finalist where it is not among them already: the candidate with the least score plus
/// `also(map)`. `patterns` must not be empty.
///
/// One list per entry of `wanted` (several orientation preferences at once: the mirror and the
/// turn of one shape): the candidates are looked at once, each preference picks its finalists
/// among them, and a finalist two preferences share is refined once.
#[allow(clippy::too_many_arguments)]
pub fn refine_candidates(
    x: &Spectrum,
    y: &Spectrum,
    patterns: impl IntoIterator<Item = Vec<f64>>,
    first: impl Fn(&[f64]) -> Vec<u32> + Sync,
    (k0, rounds, finalists): (usize, usize, usize),
    finish: impl Fn(Vec<u32>) -> Vec<u32> + Sync,
    score: impl Fn(&[u32]) -> f64 + Sync,
    (wanted, extra, involution, also): (&[Wanted<'_>], Extra<'_>, bool, Also<'_>),
) -> Vec<Vec<Finalist>> {
    let has = |w: Wanted<'_>, map: &[u32]| w.is_none_or(|w| w(map));
    // The candidates side by side (each search is parallel inside, with sequential parts
    // between its nearest-neighbour steps).
    let patterns: Vec<Vec<f64>> = patterns.into_iter().collect();
    let mut looked: Vec<Looked> = patterns
        .into_par_iter()
        .map(|signs| {
            let map = refine_map_to(x, y, first(&signs), (k0, k0), 1, extra, involution);
            let flags = wanted.iter().map(|&w| has(w, &map)).collect();
            (score(&map), flags, signs, map)
        })
        .collect();
    looked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let also_best: Vec<usize> = also
        .iter()
        .filter_map(|also| {
            let key = |l: &Looked| l.0 + also(&l.3);
            (0..looked.len()).min_by(|&a, &b| key(&looked[a]).total_cmp(&key(&looked[b])))
        })
        .collect();
    let takes: Vec<Vec<bool>> = (0..wanted.len())
        .map(|w| {
            let flags: Vec<bool> = looked.iter().map(|l| l.1[w]).collect();
            let mut take = finalists_taken(&flags, finalists);
            for &best in &also_best {
                take[best] = true;
            }
            take
        })
        .collect();
    // Each finalist any preference took, refined to the end once: (score, map).
    let done: Vec<Option<(f64, Vec<u32>)>> = looked
        .par_iter()
        .enumerate()
        .map(|(i, l)| {
            takes.iter().any(|t| t[i]).then(|| {
                let map = refine_map_to(
                    x,
                    y,
                    l.3.clone(),
                    (k0, usize::MAX),
                    rounds,
                    extra,
                    involution,
                );
                let map = finish(map);
                (score(&map), map)
            })
        })
        .collect();
    takes
        .iter()
        .zip(wanted)
        .map(|(take, &w)| {
            looked
                .iter()
                .zip(&done)
                .zip(take)
                .filter(|(_, t)| **t)
                .map(|((l, d), _)| {
                    let (score, map) = d.clone().expect("refined");
                    (score, has(w, &map), (l.2.clone(), map))
                })
                .collect()
        })
        .collect()
}

/// Which of the looked-at candidates (sorted by score; `has`: whether each has the orientation
/// wanted) become finalists: the best `finalists` by score, then as many of the best with the
/// wanted orientation as make up half.
fn finalists_taken(has: &[bool], finalists: usize) -> Vec<bool> {
    let finalists = finalists.max(1);
    let quota = finalists.div_ceil(2);
    let mut take = vec![false; has.len()];
    let mut with = 0;
    for (i, &h) in has.iter().enumerate().take(finalists) {
        take[i] = true;
        with += usize::from(h);
    }
    let mut dropped = (0..has.len().min(finalists)).rev().filter(|&i| !has[i]);
    for i in finalists..has.len() {
        if with >= quota {
            break;
        }
        if has[i] {
            match dropped.next() {
                Some(d) => take[d] = false,
                None => break,
            }
            take[i] = true;
            with += 1;
        }
    }
    take
}

#[cfg(test)]
mod tests {
    use super::{fitted_on, nearest_involution};
    use crate::embedding::Embedding;

    /// C·D for k × k row-major matrices.
    fn product(c: &[f64], d: &[f64], k: usize) -> Vec<f64> {
        (0..k * k)
            .map(|ij| (0..k).map(|l| c[ij / k * k + l] * d[l * k + ij % k]).sum())
            .collect()
    }

    #[test]
    fn the_map_fitted_on_a_sample_is_the_one_that_carries_the_bases() {
        // Φ_Y = Φ_X C under a shuffled map; the least squares on a sample of X recovers C.
        let (n, k) = (300, 4);
        let bx = Embedding {
            n,
            k,
            coords: (0..n * k)
                .map(|i| ((i / k) as f64 * (0.37 + 0.23 * (i % k) as f64) + (i % k) as f64).sin())
                .collect(),
        };
        let c: Vec<f64> = (0..k * k)
            .map(|ij| ((ij * 7 % 5) as f64 - 2.0) * 0.3)
            .collect();
        let map: Vec<u32> = (0..n as u32).map(|p| (p * 7) % n as u32).collect();
        let carried = bx.transformed(&c);
        let mut by = carried.clone();
        for p in 0..n {
            let q = map[p] as usize;
            by.coords[q * k..(q + 1) * k].copy_from_slice(carried.point(p));
        }
        let sample: Vec<usize> = (0..n).step_by(3).collect();
        let fitted = fitted_on(&bx, &by, &map, &sample);
        for (a, b) in fitted.iter().zip(&c) {
            assert!((a - b).abs() < 1e-9, "{fitted:?} against {c:?}");
        }
    }

    #[test]
    fn nearest_involution_recovers_a_perturbed_reflection() {
        // A reflection mixing the first two axes (a rotated ±1 pair) and flipping the fourth.
        let (c, s) = (0.6f64, 0.8f64);
        let k = 4;
        let truth = [
            c * c - s * s,
            2.0 * c * s,
            0.0,
            0.0,
            2.0 * c * s,
            s * s - c * c,
            0.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            0.0,
            -1.0,
        ];
        // Shrunk towards the identity and made non-symmetric, as a drifting map's C is.
        let mut m: Vec<f64> = (0..k * k)
            .map(|ij| {
                let id = if ij / k == ij % k { 1.0 } else { 0.0 };
                0.6 * truth[ij] + 0.3 * id + 0.05 * ((ij * 7 % 5) as f64 - 2.0) / 2.0
            })
            .collect();
        nearest_involution(&mut m, k);
        for (a, b) in m.iter().zip(&truth) {
            assert!((a - b).abs() < 0.15, "{m:?}");
        }
        // An orthogonal involution: symmetric, and its square is the identity.
        let square = product(&m, &m, k);
        for i in 0..k {
            for j in 0..k {
                assert!((m[i * k + j] - m[j * k + i]).abs() < 1e-12);
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((square[i * k + j] - id).abs() < 1e-9, "{square:?}");
            }
        }
        // The identity is its own nearest involution.
        let mut id: Vec<f64> = (0..9)
            .map(|ij| if ij / 3 == ij % 3 { 1.0 } else { 0.0 })
            .collect();
        nearest_involution(&mut id, 3);
        for (ij, v) in id.iter().enumerate() {
            assert!((v - if ij / 3 == ij % 3 { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
    }
}
