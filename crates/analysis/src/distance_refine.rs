//! Refinement of a vertex map X → Y by geodesic distances to anchor points, where D_g itself
//! pins each point down.
//!
//! An isometry π preserves every distance, so a vertex p of X and its image π(p) see the same
//! distances to any set of anchors and their images: D_X(p, a_i) = D_Y(π(p), π(a_i)). Given a
//! map that is right on most of the shape (what the spectral search gives), each round
//!
//! 1. takes candidate anchors spread over X by geodesic farthest-point sampling (4m of them,
//!    fixed), scores each one's consistency under the current map, the median over the others
//!    of |D_X(a, b) − c·D_Y(π(a), π(b))| (c = mean D_X / mean D_Y over all pairs, so shapes of
//!    different scale compare; a ratio measured through the map would be biased by its errors),
//!    and keeps the m most consistent:
//!    anchors in a wrongly mapped part (an arm sent to the other arm) drop out;
//! 2. maps every p to the vertex q of Y minimising Σ_i |D_X(p, a_i) − c·D_Y(q, π(a_i))|
//!    (L1, so the few wrong anchors left weigh little), over all of Y.
//!
//! 3. after the rounds, a vertex whose new image lies within `keep_within` (a fifth of Y's mean
//!    geodesic distance) of its first image keeps the first one: the anchors' distances carry
//!    the non-isometry of the two shapes and the anchors' own error, so locally the eigenbasis
//!    map is the more precise; what the anchors correct is its gross errors, parts mapped to
//!    their symmetric twin or elsewhere while the rest is right. (The callers finish with a
//!    functional-map round in the full basis, which smooths the seams.)
//!
//! Cost per round: n_X · n_Y · m additions (0.4 s for 5k × 5k with m = 64 on two cores).

use rayon::prelude::*;

use crate::ball_tree::BallTree;

/// Settings of [`refine_by_distances`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistanceRefineOptions {
    /// Anchors kept per round (0: no refinement).
    pub anchors: usize,
    /// Rounds (each re-chooses the anchors under the map of the previous one).
    pub rounds: usize,
    /// Vertices whose refined image lies within this distance of their first image (relative
    /// to Y's mean geodesic distance) keep the first image: the eigenbasis map is the more
    /// precise one locally, the anchors' job is its gross errors.
    pub keep_within: f64,
}

impl Default for DistanceRefineOptions {
    fn default() -> Self {
        DistanceRefineOptions {
            anchors: 64,
            rounds: 3,
            keep_within: 0.2,
        }
    }
}

/// `count` vertices spread over the shape by geodesic farthest-point sampling on the distance
/// matrix `d` (n × n, row-major), starting from the vertex farthest from vertex 0.
pub fn farthest_points(d: &[f32], n: usize, count: usize) -> Vec<usize> {
    let count = count.min(n);
    if count == 0 {
        return Vec::new();
    }
    let argmax = |v: &[f32]| {
        let mut best = (f32::NEG_INFINITY, 0usize);
        for (i, &x) in v.iter().enumerate() {
            if x > best.0 {
                best = (x, i);
            }
        }
        best.1
    };
    let first = argmax(&d[..n]);
    let mut chosen = vec![first];
    let mut nearest: Vec<f32> = d[first * n..(first + 1) * n].to_vec();
    while chosen.len() < count {
        let next = argmax(&nearest);
        if nearest[next] <= 0.0 {
            break;
        }
        chosen.push(next);
        for (m, &x) in nearest.iter_mut().zip(&d[next * n..(next + 1) * n]) {
            *m = m.min(x);
        }
    }
    chosen
}

/// The two distance matrices and the scale c that makes Y's comparable to X's.
#[derive(Clone, Copy)]
pub(crate) struct Pair<'a> {
    pub(crate) dx: &'a [f32],
    pub(crate) nx: usize,
    pub(crate) dy: &'a [f32],
    pub(crate) ny: usize,
    pub(crate) scale: f32,
    /// Y's mean geodesic distance (radii relative to Y are multiples of it).
    pub(crate) mean_y: f64,
    /// X's mean geodesic distance.
    mean_x: f64,
}

impl<'a> Pair<'a> {
    /// The pair with c = mean D_X / mean D_Y.
    pub(crate) fn new(dx: &'a [f32], nx: usize, dy: &'a [f32], ny: usize) -> Self {
        let mean_y = mean(dy);
        Self::with_means((dx, nx, mean(dx)), (dy, ny, mean_y))
    }

    /// The pair of a shape with itself (a self-map), its mean taken once.
    pub(crate) fn of_self(d: &'a [f32], n: usize) -> Self {
        let mean = mean(d);
        Self::with_means((d, n, mean), (d, n, mean))
    }

    /// The pair Y → X, from the means measured for this one.
    pub(crate) fn reversed(&self) -> Self {
        Self::with_means(
            (self.dy, self.ny, self.mean_y),
            (self.dx, self.nx, self.mean_x),
        )
    }

    /// The pair from each matrix's mean.
    fn with_means(
        (dx, nx, mean_x): (&'a [f32], usize, f64),
        (dy, ny, mean_y): (&'a [f32], usize, f64),
    ) -> Self {
        Pair {
            dx,
            nx,
            dy,
            ny,
            scale: (mean_x / mean_y) as f32,
            mean_y,
            mean_x,
        }
    }
}

/// The refinements' shared preconditions: both matrices square, the map covering X.
#[track_caller]
pub(crate) fn check_inputs(dx: &[f32], nx: usize, dy: &[f32], ny: usize, map: &[u32]) {
    assert_eq!(dx.len(), nx * nx, "X's distance matrix is not n × n");
    assert_eq!(dy.len(), ny * ny, "Y's distance matrix is not n × n");
    assert_eq!(map.len(), nx, "the map does not cover X");
}

/// The `m` candidates most consistent under `map` (step 1 of the module doc).
pub(crate) fn consistent_anchors(
    pair: Pair<'_>,
    map: &[u32],
    candidates: &[usize],
    m: usize,
) -> Vec<usize> {
    let Pair {
        dx,
        nx,
        dy,
        ny,
        scale,
        ..
    } = pair;
    let image = |a: usize| map[a] as usize;
    let mut scored: Vec<(f32, usize)> = candidates
        .iter()
        .map(|&a| {
            let mut errors: Vec<f32> = candidates
                .iter()
                .filter(|&&b| b != a)
                .map(|&b| (dx[a * nx + b] - scale * dy[image(a) * ny + image(b)]).abs())
                .collect();
            let mid = errors.len() / 2;
            let median = if errors.is_empty() {
                0.0
            } else {
                *errors.select_nth_unstable_by(mid, f32::total_cmp).1
            };
            (median, a)
        })
        .collect();
    scored.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    scored.into_iter().take(m).map(|(_, a)| a).collect()
}

/// `scale` × D_Y(q, b_i) for every vertex q of Y and every `images[i]` = b_i, row-major
/// ny × images.len() (one vertex's distances to all the images contiguous). D_Y is symmetric:
/// row b holds D_Y(q, b) for every q.
pub(crate) fn scaled_distances_to(dy: &[f32], ny: usize, images: &[usize], scale: f32) -> Vec<f32> {
    let m = images.len();
    let mut out = vec![0.0f32; ny * m];
    for (i, &b) in images.iter().enumerate() {
        for (q, &v) in dy[b * ny..(b + 1) * ny].iter().enumerate() {
            out[q * m + i] = scale * v;
        }
    }
    out
}

/// One matching pass: each vertex of X to the vertex of Y whose distances to the anchors'
/// images best match its own distances to the anchors (L1, step 2 of the module doc); the
/// search for p starts from its current image `map[p]`.
fn match_by_distances(
    pair: Pair<'_>,
    anchors: &[usize],
    images: &[usize],
    map: &[u32],
) -> Vec<u32> {
    let Pair {
        dx,
        nx,
        dy,
        ny,
        scale,
        ..
    } = pair;
    let m = anchors.len();
    // Y's descriptors, row-major ny × m, so the inner loop runs over contiguous memory.
    let ey = scaled_distances_to(dy, ny, images, scale);
    let tree = BallTree::new(&ey, m.max(1));
    (0..nx)
        .into_par_iter()
        .map(|p| {
            let desc: Vec<f32> = anchors.iter().map(|&a| dx[a * nx + p]).collect();
            tree.nearest_from(&desc, map[p])
        })
        .collect()
}

/// The mean of a distance matrix's entries.
pub fn mean(d: &[f32]) -> f64 {
    d.par_chunks(1 << 16)
        .map(|c| c.iter().map(|&x| x as f64).sum::<f64>())
        .sum::<f64>()
        / d.len().max(1) as f64
}

/// The map X → Y refined by geodesic distances to anchors (module doc); `dx`, `dy` are the
/// two distance matrices (row-major, square, symmetric), `map[p]` the current image of p.
/// X = Y refines a self-map (a symmetry).
pub fn refine_by_distances(
    dx: &[f32],
    nx: usize,
    dy: &[f32],
    ny: usize,
    map: Vec<u32>,
    options: DistanceRefineOptions,
) -> Vec<u32> {
    check_inputs(dx, nx, dy, ny, &map);
    refine_by_distances_in(Pair::new(dx, nx, dy, ny), map, options)
}

/// [`refine_by_distances`] for a pair whose scale is known (checked inputs).
pub(crate) fn refine_by_distances_in(
    pair: Pair<'_>,
    mut map: Vec<u32>,
    options: DistanceRefineOptions,
) -> Vec<u32> {
    let Pair { dx, nx, dy, ny, .. } = pair;
    let m = options.anchors.min(nx);
    if m == 0 {
        return map;
    }
    let candidates = farthest_points(dx, nx, 4 * m);
    let first = map.clone();
    for round in 0..options.rounds {
        let anchors = consistent_anchors(pair, &map, &candidates, m);
        let images: Vec<usize> = anchors.iter().map(|&a| map[a] as usize).collect();
        let next = match_by_distances(pair, &anchors, &images, &map);
        let changed = next.iter().zip(&map).filter(|(a, b)| a != b).count();
        tracing::debug!(round, changed, pair.scale, "distance refinement");
        map = next;
        if changed == 0 {
            break;
        }
    }
    let radius = (options.keep_within * pair.mean_y) as f32;
    let mut kept = 0usize;
    for (image, &was) in map.iter_mut().zip(&first) {
        if dy[*image as usize * ny + was as usize] < radius {
            *image = was;
            kept += 1;
        }
    }
    tracing::debug!(kept, of = nx, "distance refinement: first images kept");
    map
}
