//! The last, local refinement of a vertex map X → Y: each vertex moves, within a small
//! neighbourhood of its image, to the vertex whose geodesic distances to the images of its
//! *nearest* anchors best match its own.
//!
//! The global refinements before it ([`crate::refine`] in the low-order eigenbasis of D_g,
//! [`crate::distance_refine`] over distances to anchors spread over the whole shape) find the
//! right part of Y for every vertex but not the right vertex: 20 eigenvectors of D_g resolve
//! the shape only coarsely, and distances to far anchors carry the non-isometry of two poses
//! (it grows with the distance). Started from the ground truth of BCICP FAUST tr_reg_001 →
//! tr_reg_004 they move it to 0.040 mean error. Distances to *near* anchors are what an isometry
//! preserves best, so each round here
//!
//! 1. takes the images of `anchors` vertices of X spread by geodesic farthest-point sampling
//!    under the current map;
//! 2. moves every vertex p of X to the vertex q among the `candidates` nearest its current image
//!    (on Y) minimising Σ_i |D_X(p, a_i) − c·D_Y(q, π(a_i))| over the `nearest` anchors a_i of p
//!    (c = mean D_X / mean D_Y, as in [`crate::distance_refine`]);
//!
//! until a round changes nothing or after `rounds`. A local search cannot jump to another part
//! of Y, so it keeps what the global steps decided (a symmetric twin stays a twin) and only
//! sharpens the map: from the ground truth above it goes to 0.013; the found map goes from
//! 0.050 to 0.032 mean error. Cost per round: n_X · candidates · nearest lookups (5k × 200 × 32:
//! a few tens of milliseconds) for the vertices due — after the first round only those whose
//! image or nearest anchors' images moved in the last one — plus one n_Y column per moved anchor.

use std::borrow::Cow;

use rayon::prelude::*;

use crate::distance_refine::{Pair, check_inputs, farthest_points};

/// Settings of [`refine_locally`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalRefineOptions {
    /// Anchors spread over X by farthest-point sampling (0: no local refinement).
    pub anchors: usize,
    /// How many of them, the nearest to each vertex, score its candidate images.
    pub nearest: usize,
    /// Candidate images of a vertex: this many vertices of Y nearest its current image (itself
    /// included).
    pub candidates: usize,
    /// Rounds at most (each re-reads the anchors' images under the map of the previous one).
    pub rounds: usize,
    /// Candidates around each vertex's image in the map given rather than in the previous
    /// round's: the rounds cannot drift a part away (after [`crate::coverage`] has moved it).
    pub tethered: bool,
}

impl Default for LocalRefineOptions {
    fn default() -> Self {
        LocalRefineOptions {
            anchors: 512,
            nearest: 32,
            candidates: 200,
            rounds: 30,
            tethered: false,
        }
    }
}

/// For every row of the row-major matrix `d` of `width` columns, the column indices of its
/// `count` smallest entries, ascending by entry (ties by index): row-major rows × count.
fn smallest_in_rows(d: &[f32], width: usize, count: usize) -> Vec<u32> {
    let count = count.min(width);
    if count == 0 {
        return Vec::new();
    }
    d.par_chunks_exact(width)
        .map_init(
            || Vec::with_capacity(width),
            |scratch: &mut Vec<i32>, row| smallest_in_row(row, count, scratch),
        )
        .flatten_iter()
        .collect()
}

/// An integer that orders as `v` does under `f32::total_cmp` (the same bit transform).
#[inline(always)]
fn total_key(v: f32) -> i32 {
    let bits = v.to_bits() as i32;
    bits ^ (((bits >> 31) as u32) >> 1) as i32
}

/// The column indices of the `count` (≥ 1, ≤ row length) smallest entries of `row`, ascending
/// by entry under `total_cmp`, ties by index: the `count`-th smallest value found by selection
/// on a copy of the values' integer keys ([`total_key`]: integer comparisons, not float ones),
/// then the entries below it and as many equal to it as fill the count, in index order,
/// sorted.
fn smallest_in_row(row: &[f32], count: usize, scratch: &mut Vec<i32>) -> Vec<u32> {
    scratch.clear();
    scratch.extend(row.iter().map(|&v| total_key(v)));
    let (_, &mut threshold, _) = scratch.select_nth_unstable(count - 1);
    let below = row.iter().filter(|&&v| total_key(v) < threshold).count();
    let mut equal_left = count - below;
    let mut order: Vec<(i32, u32)> = Vec::with_capacity(count);
    for (c, &v) in row.iter().enumerate() {
        let key = total_key(v);
        match key.cmp(&threshold) {
            std::cmp::Ordering::Less => order.push((key, c as u32)),
            std::cmp::Ordering::Equal if equal_left > 0 => {
                equal_left -= 1;
                order.push((key, c as u32));
            }
            _ => {}
        }
    }
    order.sort_unstable();
    order.into_iter().map(|(_, c)| c).collect()
}

/// The map X → Y refined locally (module doc); `dx`, `dy` are the two distance matrices
/// (row-major, square, symmetric), `map[p]` the current image of p.
pub fn refine_locally(
    dx: &[f32],
    nx: usize,
    dy: &[f32],
    ny: usize,
    map: Vec<u32>,
    options: LocalRefineOptions,
) -> Vec<u32> {
    // LocalRefiner::refine checks the inputs.
    LocalRefiner::new(Pair::new(dx, nx, dy, ny), options).refine(map, options.tethered)
}

/// What [`refine_locally`] precomputes for a pair of shapes (X's anchors and each vertex's
/// nearest ones, each vertex of Y's nearest vertices), built once and reused by every local
/// refinement of maps between them: a correspondence sharpens each finalist, the repaired map
/// and the filled one, and the neighbour lists of Y cost more than a refinement's rounds.
pub struct LocalRefiner<'a> {
    dx: &'a [f32],
    nx: usize,
    dy: &'a [f32],
    ny: usize,
    options: LocalRefineOptions,
    /// X's anchors (farthest points).
    anchors: Vec<usize>,
    /// nx × k: each vertex's distances to its nearest anchors, in the order of `near`.
    own_near: Vec<f32>,
    /// nx × k: each vertex's nearest anchors, as indices into `anchors`.
    near: Vec<u32>,
    /// ny × candidates: each vertex of Y's nearest vertices (computed, or given by a caller
    /// that has them: [`LocalRefiner::sharing`]).
    around: Cow<'a, [u32]>,
    /// Each vertex of Y's place in [`locality_order`].
    rank: Vec<u32>,
    /// `around` with each vertex given by its place in [`locality_order`].
    around_ranked: Vec<u32>,
    /// mean D_X / mean D_Y.
    scale: f32,
}

impl<'a> LocalRefiner<'a> {
    /// The precomputation for maps from X to Y (the pair's distance matrices and scale) with these settings
    /// (`options.tethered` is chosen per [`LocalRefiner::refine`]).
    pub(crate) fn new(pair: Pair<'a>, options: LocalRefineOptions) -> Self {
        Self::sharing(pair, options, None)
    }

    /// [`LocalRefiner::new`] taking Y's nearest-vertex lists from `around` where they are those
    /// it would compute (another refiner's into Y with as many candidates: [`LocalRefiner::around`]).
    pub(crate) fn sharing(
        pair: Pair<'a>,
        options: LocalRefineOptions,
        around: Option<&'a [u32]>,
    ) -> Self {
        let Pair { dx, nx, dy, ny, .. } = pair;
        assert_eq!(dx.len(), nx * nx, "X's distance matrix is not n_X × n_X");
        assert_eq!(dy.len(), ny * ny, "Y's distance matrix is not n_Y × n_Y");
        let anchors = farthest_points(dx, nx, options.anchors.min(nx));
        let k = options.nearest.min(anchors.len());
        let c = options.candidates.min(ny);
        let idle = k == 0 || c == 0 || options.rounds == 0;
        let m = anchors.len();
        let (own_near, near, around, rank) = if idle {
            (Vec::new(), Vec::new(), Cow::Borrowed(&[][..]), Vec::new())
        } else {
            let mut by_anchor = vec![0.0f32; nx * m];
            by_anchor
                .par_chunks_mut(m.max(1))
                .enumerate()
                .for_each(|(p, row)| {
                    for (r, &a) in row.iter_mut().zip(&anchors) {
                        *r = dx[p * nx + a];
                    }
                });
            let near = smallest_in_rows(&by_anchor, m, k);
            let own_near = near
                .chunks_exact(k)
                .zip(by_anchor.chunks_exact(m))
                .flat_map(|(mine, own)| mine.iter().map(|&i| own[i as usize]))
                .collect();
            let around = match around.filter(|a| a.len() == ny * c) {
                Some(a) => Cow::Borrowed(a),
                None => Cow::Owned(smallest_in_rows(dy, ny, c)),
            };
            (own_near, near, around, locality_order(dy, ny))
        };
        let around_ranked = around.iter().map(|&q| rank[q as usize]).collect();
        LocalRefiner {
            dx,
            nx,
            dy,
            ny,
            options,
            anchors,
            own_near,
            near,
            around,
            rank,
            around_ranked,
            scale: pair.scale,
        }
    }

    /// Each vertex of Y's nearest vertices (ny × candidates, row-major; empty when idle).
    pub(crate) fn around(&self) -> &[u32] {
        &self.around
    }

    /// Y's distances to the images of X's anchors under `map`, anchors × n_Y, each anchor's row
    /// in the locality order of Y and scaled to X's distances.
    fn distances_to_images(&self, map: &[u32]) -> Vec<f32> {
        let ny = self.ny;
        let mut to_images = vec![0.0f32; self.anchors.len() * ny];
        to_images
            .par_chunks_mut(ny)
            .zip(&self.anchors)
            .for_each(|(row, &a)| self.fill(row, map[a] as usize));
        to_images
    }

    /// One row of [`LocalRefiner::distances_to_images`]: Y's distances to `image`.
    fn fill(&self, row: &mut [f32], image: usize) {
        let ny = self.ny;
        for (&r, &v) in self.rank.iter().zip(&self.dy[image * ny..(image + 1) * ny]) {
            row[r as usize] = self.scale * v;
        }
    }

    /// Every vertex p's first `count` candidate images around `map[p]` and their costs, the
    /// summed mismatch of the distances to p's nearest anchors and to their images (as a round
    /// of [`LocalRefiner::refine`] scores them): n_X × count each, row-major. Empty when idle.
    pub(crate) fn candidate_costs(&self, map: &[u32], count: usize) -> (Vec<u32>, Vec<f32>) {
        check_inputs(self.dx, self.nx, self.dy, self.ny, map);
        if self.around.is_empty() {
            return (Vec::new(), Vec::new());
        }
        let (ny, c) = (self.ny, self.options.candidates.min(self.ny));
        let count = count.min(c);
        let k = self.options.nearest.min(self.anchors.len());
        let to_images = self.distances_to_images(map);
        let mut candidates = vec![0u32; self.nx * count];
        candidates
            .par_chunks_mut(count.max(1))
            .zip(map)
            .for_each(|(row, &centre)| {
                let centre = centre as usize;
                row.copy_from_slice(&self.around[centre * c..centre * c + count]);
            });
        // The vertices in the order of their images on Y (neighbours in it read the same
        // entries of `to_images`), each cost summed from −0 (as `sum` does) over the vertex's
        // anchors in order; then each row put in its vertex's place.
        let order = self.in_image_order((0..self.nx as u32).collect(), |p| map[p] as usize);
        let mut sorted = vec![0.0f32; self.nx * count];
        sorted
            .par_chunks_mut(count.max(1))
            .zip(&order)
            .for_each(|(row, &p)| {
                let p = p as usize;
                let near = &self.near[p * k..(p + 1) * k];
                let own = &self.own_near[p * k..(p + 1) * k];
                let centre = map[p] as usize;
                let ranked = &self.around_ranked[centre * c..centre * c + count];
                // LANES candidates side by side (independent sums, each in order).
                for (costs, rs) in row.chunks_mut(LANES).zip(ranked.chunks(LANES)) {
                    let rs = lane_ranks(rs);
                    let mut sum = [-0.0f32; LANES];
                    for (&i, &o) in near.iter().zip(own) {
                        let row = &to_images[i as usize * ny..(i as usize + 1) * ny];
                        for l in 0..LANES {
                            sum[l] += (o - row[rs[l]]).abs();
                        }
                    }
                    costs.copy_from_slice(&sum[..costs.len()]);
                }
            });
        let mut costs = vec![0.0f32; self.nx * count];
        for (row, &p) in sorted.chunks_exact(count.max(1)).zip(&order) {
            let p = p as usize;
            costs[p * count..(p + 1) * count].copy_from_slice(row);
        }
        (candidates, costs)
    }

    /// `vertices` of X sorted by the place of their `image` on Y in [`locality_order`] (ties by
    /// vertex): neighbours in this order read the same entries of the anchors' distance table.
    fn in_image_order(&self, mut vertices: Vec<u32>, image: impl Fn(usize) -> usize) -> Vec<u32> {
        vertices.sort_unstable_by_key(|&p| (self.rank[image(p as usize)], p));
        vertices
    }

    /// How many anchors score each vertex's candidates (the terms of a cost).
    pub(crate) fn terms(&self) -> usize {
        self.options.nearest.min(self.anchors.len())
    }

    /// `map` refined locally (module doc); `tethered` as [`LocalRefineOptions::tethered`].
    pub fn refine(&self, mut map: Vec<u32>, tethered: bool) -> Vec<u32> {
        let (nx, ny) = (self.nx, self.ny);
        check_inputs(self.dx, nx, self.dy, ny, &map);
        if self.around.is_empty() {
            return map;
        }
        let m = self.anchors.len();
        let k = self.options.nearest.min(m);
        let c = self.options.candidates.min(ny);
        let (near, own_near, around) = (&self.near, &self.own_near, &self.around);
        let around_ranked = &self.around_ranked;
        let start = map.clone();
        // Y's distances to the anchors' images, anchors × ny (each anchor's row in the locality
        // order of Y, so that a neighbourhood's entries lie close together), scaled to X's.
        let mut to_images = self.distances_to_images(&map);
        // A vertex's best image depends only on its own image (the centre of its candidates)
        // and on its nearest anchors' images: where none of them moved in the last round, it
        // stays where that round put it. Every vertex is due in the first round.
        let mut due = vec![true; nx];
        for round in 0..self.options.rounds {
            let centre = |p: usize| if tethered { start[p] } else { map[p] } as usize;
            // The vertices due, in the order of their centres on Y: neighbours in this order
            // read the same entries of `to_images`.
            let due_now = (0..nx as u32).filter(|&p| due[p as usize]).collect();
            let order = self.in_image_order(due_now, centre);
            let best: Vec<u32> = order
                .par_iter()
                .map_init(
                    || Vec::with_capacity(k),
                    |rows: &mut Vec<usize>, &p| {
                        let p = p as usize;
                        rows.clear();
                        rows.extend(near[p * k..(p + 1) * k].iter().map(|&i| i as usize * ny));
                        let own = &own_near[p * k..(p + 1) * k];
                        let centre = centre(p);
                        let span = centre * c..(centre + 1) * c;
                        let candidates = (&around[span.clone()], &around_ranked[span]);
                        best_candidate(&to_images, rows, own, candidates, map[p])
                    },
                )
                .collect();
            let mut next = map.clone();
            for (&p, &q) in order.iter().zip(&best) {
                next[p as usize] = q;
            }
            let moved: Vec<bool> = next.iter().zip(&map).map(|(a, b)| a != b).collect();
            let changed = moved.iter().filter(|&&m| m).count();
            tracing::debug!(round, changed, checked = order.len(), "local refinement");
            map = next;
            if changed == 0 {
                break;
            }
            // The anchors whose images moved: their rows of Y's distances, and the vertices
            // they are near to (or that moved themselves), are due again.
            // (In parallel: in the first rounds most anchors move, and these rows are the
            // round's largest sequential part.)
            let anchor_moved: Vec<bool> = self.anchors.iter().map(|&a| moved[a]).collect();
            to_images
                .par_chunks_mut(ny)
                .zip(&self.anchors)
                .zip(&anchor_moved)
                .filter(|(_, moved)| **moved)
                .for_each(|((row, &a), _)| self.fill(row, map[a] as usize));
            due = (0..nx)
                .into_par_iter()
                .map(|p| {
                    moved[p]
                        || near[p * k..(p + 1) * k]
                            .iter()
                            .any(|&i| anchor_moved[i as usize])
                })
                .collect();
        }
        map
    }
}

/// How many candidates [`best_candidate`] (and [`LocalRefiner::candidate_costs`]) score side by
/// side.
const LANES: usize = 4;

/// A block of at most [`LANES`] (≥ 1) candidates' ranks, one per lane: a short last block
/// repeats its last rank in the lanes left over (summed, never used).
#[inline(always)]
fn lane_ranks(ranks: &[u32]) -> [usize; LANES] {
    std::array::from_fn(|l| ranks[l.min(ranks.len() - 1)] as usize)
}

/// The candidate (`ids`, with their places `ranked` in the rows of `to_images`) whose entries
/// in the rows starting at `rows` differ least, in L1, from `own`; `fallback` where none has a
/// finite cost below infinity. The first of equal costs wins; each cost is summed in the
/// order of `rows`, so the result is that of scoring the candidates one after another.
/// `LANES` candidates are summed side by side (independent additions; a last, short block
/// repeats its last candidate in the lanes left over, which are not compared); a block is left
/// after a group of 8 terms once every partial sum has reached the best cost before the block
/// (the terms are ≥ 0, so no whole sum of the block could beat it).
fn best_candidate(
    to_images: &[f32],
    rows: &[usize],
    own: &[f32],
    (ids, ranked): (&[u32], &[u32]),
    fallback: u32,
) -> u32 {
    let mut best = (f32::INFINITY, fallback);
    // Every lookup below is of a row start plus a rank: inside the table where the largest of
    // each is (checked once here, not at each of the lookups).
    let last_row = rows.iter().copied().max().unwrap_or(0);
    let last_rank = ranked.iter().copied().max().unwrap_or(0) as usize;
    assert!(
        ranked.is_empty() || last_row + last_rank < to_images.len(),
        "a candidate's rank or an anchor's row beyond the table"
    );
    for (qs, rs) in ids.chunks(LANES).zip(ranked.chunks(LANES)) {
        let rs = lane_ranks(rs);
        let mut cost = [0.0f32; LANES];
        for (few, own) in rows.chunks(8).zip(own.chunks(8)) {
            for (&row, &o) in few.iter().zip(own) {
                for l in 0..LANES {
                    // SAFETY: row ≤ last_row and rs[l] ≤ last_rank, whose sum is inside the
                    // table (asserted above).
                    let t = unsafe { *to_images.get_unchecked(row + rs[l]) };
                    cost[l] += (o - t).abs();
                }
            }
            if cost.iter().all(|&v| v >= best.0) {
                break;
            }
        }
        for (&cost, &q) in cost.iter().zip(qs) {
            if cost < best.0 {
                best = (cost, q);
            }
        }
    }
    best.1
}

/// An order of Y's vertices that keeps neighbours close (as each vertex's place in it): the
/// vertices grouped by their nearest of n/32 farthest-point centres, the groups chained from
/// each centre to the nearest one not yet taken, each group by distance to its centre.
fn locality_order(dy: &[f32], ny: usize) -> Vec<u32> {
    let centres = farthest_points(dy, ny, (ny / 32).max(1));
    let mut group = vec![(f32::INFINITY, 0usize); ny];
    for (g, &c) in centres.iter().enumerate() {
        for (slot, &d) in group.iter_mut().zip(&dy[c * ny..(c + 1) * ny]) {
            if d < slot.0 {
                *slot = (d, g);
            }
        }
    }
    let mut chain = vec![usize::MAX; centres.len()];
    let mut at = 0;
    for place in 0..centres.len() {
        chain[at] = place;
        let row = &dy[centres[at] * ny..(centres[at] + 1) * ny];
        at = (0..centres.len())
            .filter(|&g| chain[g] == usize::MAX)
            .min_by(|&a, &b| row[centres[a]].total_cmp(&row[centres[b]]))
            .unwrap_or(0);
    }
    let mut order: Vec<usize> = (0..ny).collect();
    order.sort_unstable_by(|&a, &b| {
        let (ga, gb) = (group[a], group[b]);
        (chain[ga.1].cmp(&chain[gb.1]))
            .then(ga.0.total_cmp(&gb.0))
            .then(a.cmp(&b))
    });
    let mut rank = vec![0u32; ny];
    for (place, &q) in order.iter().enumerate() {
        rank[q] = place as u32;
    }
    rank
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smallest_in_rows_is_a_full_sort_cut_short() {
        // Rows with repeated values (ties by index) and signed zeros (ordered by total_cmp).
        let width = 37;
        let d: Vec<f32> = (0..width * 9)
            .map(|i| match i % 11 {
                0 => 0.0,
                1 => -0.0,
                r => ((i * 7919) % 13) as f32 * 0.5 + r as f32 * 0.0,
            })
            .collect();
        for count in [1, 2, 5, 13, 36, 37, 50] {
            let got = smallest_in_rows(&d, width, count);
            let want: Vec<u32> = d
                .chunks_exact(width)
                .flat_map(|row| {
                    let mut order: Vec<(f32, u32)> = row
                        .iter()
                        .enumerate()
                        .map(|(c, &v)| (v, c as u32))
                        .collect();
                    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                    order.truncate(count.min(width));
                    order.into_iter().map(|(_, c)| c)
                })
                .collect();
            assert_eq!(got, want, "count {count}");
        }
    }
    #[test]
    fn best_candidate_is_the_first_least_cost() {
        // A 3 × 11 table with repeated values, so that costs tie; 7 candidates (a block of
        // LANES and a tail) in every rotation, and rows in a few orders.
        let width = 11;
        let table: Vec<f32> = (0..3 * width)
            .map(|i| ((i * 37) % 5) as f32 * 0.25)
            .collect();
        let own = [0.25f32, 0.5, 0.0, 0.75, 0.25, 0.5, 0.0, 0.25, 1.0];
        for rows in [
            vec![0, 11, 22],
            vec![22, 0, 11, 11, 0, 22, 11, 0, 22],
            vec![11],
        ] {
            let own = &own[..rows.len()];
            for shift in 0..width {
                let ids: Vec<u32> = (0..7).map(|j| ((j + shift) % width) as u32 + 100).collect();
                let ranked: Vec<u32> = ids.iter().map(|&q| q - 100).collect();
                let cost = |r: u32| -> f32 {
                    let mut s = 0.0f32;
                    for (&row, &o) in rows.iter().zip(own) {
                        s += (o - table[row + r as usize]).abs();
                    }
                    s
                };
                let mut want = (f32::INFINITY, 7u32);
                for (&q, &r) in ids.iter().zip(&ranked) {
                    if cost(r) < want.0 {
                        want = (cost(r), q);
                    }
                }
                let got = best_candidate(&table, &rows, own, (&ids, &ranked), 7);
                assert_eq!(got, want.1, "rows {rows:?}, shift {shift}");
            }
        }
    }
}
