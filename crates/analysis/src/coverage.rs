//! Filling the parts of Y that a map X → Y leaves uncovered.
//!
//! A map that sends two parts of X onto one part of Y (both hind legs of a cat onto one hind
//! leg, a leg onto the tail) leaves a part of Y with no vertex mapped anywhere near it. The truth
//! covers Y; and the refinements before this one cannot see the hole: each vertex picks its
//! image on its own, and the doubled part fits the distances as well as the truth does where the
//! two poses are not isometric enough (BCICP TOSCA cat1 → cat10: the truth distorts D_g by 0.122,
//! the found map with a hind leg on its twin by 0.081). On the 8 worst BCICP TOSCA maps 10–21 %
//! of Y lay over 0.1 × Y's mean geodesic distance from every image, and 61–96 % of the true
//! images of their worst-mapped eighth of the points lay there, against 0–5 % for the others.
//!
//! Each round
//!
//! 1. finds the uncovered vertices U of Y: those farther than `radius` × Y's mean geodesic
//!    distance from every image;
//! 2. takes the anchors most consistent under the map, as [`crate::distance_refine`] does;
//! 3. for every vertex p of X, finds the vertex u of U whose distances to the anchors' images best
//!    match p's own distances to the anchors (L1);
//! 4. moves whole patches of X — the Voronoi cells of 4m farthest points — whose vertices match
//!    there better in sum than at their current images (single vertices come out scattered, and
//!    the sharpening after pulls them back).
//!
//! The caller sharpens the result (`crate::local_refine`, tethered) and keeps it only if it
//! covers at least [`COVERAGE_GAIN`] more of Y and scores within [`COVERAGE_SLACK`] of the map
//! it came from. Cost per round: n_Y · |images| comparisons for U, then
//! n_X lookups among |U| descriptors of m distances.

use rayon::prelude::*;

use crate::ball_tree::BallTree;
use crate::distance_refine::{
    Pair, check_inputs, consistent_anchors, farthest_points, mean, scaled_distances_to,
};

/// A filled map is kept only if it leaves at least this fraction of Y fewer vertices uncovered
/// (after sharpening: where the distances pull the moved part back, nothing is gained).
pub const COVERAGE_GAIN: f64 = 0.01;

/// … and only if its score (distortion, ball areas, orientation) is at most this many times the
/// map's: where the two poses are not isometric enough the truth distorts D_g more than a map
/// with a part doubled (BCICP TOSCA cat1 → cat10: 0.122 against 0.081), so the score alone would
/// refuse every fill, but a fill that wrecks the map's fit is refused.
pub const COVERAGE_SLACK: f64 = 1.1;

/// Settings of [`fill_uncovered`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoverageOptions {
    /// Rounds (0: no filling).
    pub rounds: usize,
    /// A vertex of Y is uncovered when it lies farther than this (relative to Y's mean geodesic
    /// distance) from every image.
    pub radius: f64,
    /// Anchors kept per round (of 4× as many farthest points), as in
    /// [`crate::distance_refine::DistanceRefineOptions::anchors`].
    pub anchors: usize,
}

impl Default for CoverageOptions {
    fn default() -> Self {
        CoverageOptions {
            rounds: 2,
            radius: 0.1,
            anchors: 64,
        }
    }
}

/// The vertices of Y farther than `radius` (absolute) from every image of `map`, ascending.
pub fn uncovered(dy: &[f32], ny: usize, map: &[u32], radius: f32) -> Vec<usize> {
    let mut hit = vec![false; ny];
    for &q in map {
        hit[q as usize] = true;
    }
    let images: Vec<usize> = (0..ny).filter(|&q| hit[q]).collect();
    (0..ny)
        .into_par_iter()
        .filter(|&q| {
            let row = &dy[q * ny..(q + 1) * ny];
            images.iter().all(|&b| row[b] > radius)
        })
        .collect()
}

/// The fraction of Y's vertices farther than `radius` × Y's mean geodesic distance from every
/// image of `map`.
pub fn uncovered_fraction(dy: &[f32], ny: usize, map: &[u32], radius: f64) -> f64 {
    uncovered_fraction_within(dy, ny, map, radius * mean(dy))
}

/// [`uncovered_fraction`] with the radius given as a distance.
pub(crate) fn uncovered_fraction_within(dy: &[f32], ny: usize, map: &[u32], radius: f64) -> f64 {
    uncovered(dy, ny, map, radius as f32).len() as f64 / ny.max(1) as f64
}

/// `map` with X's vertices moved into the uncovered parts of Y where their distances to
/// consistent anchors match better there (module doc); None when nothing of Y is uncovered (the
/// map is unchanged).
pub fn fill_uncovered(
    dx: &[f32],
    nx: usize,
    dy: &[f32],
    ny: usize,
    map: &[u32],
    options: CoverageOptions,
) -> Option<Vec<u32>> {
    check_inputs(dx, nx, dy, ny, map);
    fill_uncovered_in(Pair::new(dx, nx, dy, ny), map, options)
}

/// [`fill_uncovered`] for a pair whose scale is known (checked inputs).
pub(crate) fn fill_uncovered_in(
    pair: Pair<'_>,
    map: &[u32],
    options: CoverageOptions,
) -> Option<Vec<u32>> {
    let Pair { dx, nx, dy, ny, .. } = pair;
    let m = options.anchors.min(nx);
    if m == 0 || options.rounds == 0 {
        return None;
    }
    let radius = (options.radius * pair.mean_y) as f32;
    let candidates = farthest_points(dx, nx, 4 * m);
    // Patches: the Voronoi cells of the candidates on X.
    let patches = &candidates;
    let patch: Vec<usize> = (0..nx)
        .into_par_iter()
        .map(|p| {
            (0..patches.len())
                .min_by(|&i, &j| dx[patches[i] * nx + p].total_cmp(&dx[patches[j] * nx + p]))
                .expect("at least one patch")
        })
        .collect();
    let mut map = map.to_vec();
    let mut moved_any = false;
    for round in 0..options.rounds {
        let holes = uncovered(dy, ny, &map, radius);
        if holes.is_empty() {
            break;
        }
        let anchors = consistent_anchors(pair, &map, &candidates, m);
        let images: Vec<usize> = anchors.iter().map(|&a| map[a] as usize).collect();
        let m = anchors.len();
        // Every vertex of Y's distances to the images (ny × m), and the holes' rows of it.
        let all = scaled_distances_to(dy, ny, &images, pair.scale);
        let in_holes: Vec<f32> = holes
            .iter()
            .flat_map(|&q| all[q * m..(q + 1) * m].iter().copied())
            .collect();
        let tree = BallTree::new(&in_holes, m);
        let cost = |desc: &[f32], q: usize| -> f32 {
            desc.iter()
                .zip(&all[q * m..(q + 1) * m])
                .map(|(a, b)| (a - b).abs())
                .sum()
        };
        // Per vertex of X: its best image among the holes, that cost, and its current cost.
        let proposals: Vec<(u32, f32, f32)> = (0..nx)
            .into_par_iter()
            .map(|p| {
                let desc: Vec<f32> = anchors.iter().map(|&a| dx[a * nx + p]).collect();
                let hole = holes[tree.nearest_from(&desc, 0) as usize];
                (hole as u32, cost(&desc, hole), cost(&desc, map[p] as usize))
            })
            .collect();
        // Parts move whole: each patch of X (the Voronoi cell of a farthest point) whose
        // vertices fit the holes better in sum moves there.
        let mut gain = vec![0.0f64; patches.len()];
        for (p, &(_, there, here)) in proposals.iter().enumerate() {
            gain[patch[p]] += (here - there) as f64;
        }
        let next: Vec<u32> = (0..nx)
            .map(|p| {
                if gain[patch[p]] > 0.0 {
                    proposals[p].0
                } else {
                    map[p]
                }
            })
            .collect();
        let moved = next.iter().zip(&map).filter(|(a, b)| a != b).count();
        tracing::debug!(round, uncovered = holes.len(), moved, "coverage");
        map = next;
        if moved == 0 {
            break;
        }
        moved_any = true;
    }
    moved_any.then_some(map)
}
