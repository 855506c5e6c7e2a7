//! The balanced refinement of a map X → Y: the local refinement's anchors placed by an
//! area-balanced assignment instead of each vertex's own best image.
//!
//! The steps before it are driven by D_g alone, and between two poses that are not quite
//! isometric (two people, a cat that stretches) the map that distorts D_g least is not the true
//! one: it crowds parts of X onto part of Y's image and leaves the rest of Y bare (tuning half,
//! FAUST tr_reg_001 → 024: a tenth of Y's vertices receive three or more vertices of X, and 23 %
//! of Y lies farther than 0.02 √area from every image, against 1 % for the truth). The local
//! refinement ([`crate::local_refine`]) cannot mend that: its anchors sit where the crowded map
//! put them, and every vertex follows its anchors.
//!
//! Each round here
//!
//! 1. scores the `candidates` nearest vertices of Y around each vertex's image by the local
//!    refinement's cost C(p, q) (the mismatch of the distances to p's nearest anchors and to their
//!    images), in units of `epsilon` · √area(X) per anchor;
//! 2. solves the entropic optimal transport between X's and Y's vertex areas over those
//!    candidates (Sinkhorn's scaling, `iterations` steps, Y's scaling kept from the round
//!    before): plan(p, q) ∝ exp(−C(p, q)/ε) with every vertex of X and of Y carrying its area;
//! 3. moves each vertex to its candidate of largest plan: no part of Y can take more than its
//!    share of X.
//!
//! The balanced map is noisy (a plan's row has several near-equal entries), but its anchors are
//! spread as the truth spreads them; the local refinement started from it then sharpens it
//! against anchors that are where they should be.
//! Cost per round: n_X · candidates · nearest lookups and `iterations` passes over n_X ·
//! candidates entries (5k × 128: about 20 ms).

use rayon::prelude::*;

use crate::distance_refine::Pair;
use crate::local_refine::{LocalRefineOptions, LocalRefiner};

/// Settings of the balanced refinement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BalanceOptions {
    /// Rounds of transport (0: no balanced refinement). 8: on the tuning half, with every step
    /// after it, 16 / 8 / 4 rounds gave TOSCA cat + horse 83 pairs 0.0311 / 0.0309 / 0.0318 and
    /// FAUST tr_reg_000–024 32 pairs 0.0191 / 0.0190 / 0.0191 (flips counted, none): half the
    /// rounds for no loss (about 0.25 s less a 5k pair).
    pub rounds: usize,
    /// Candidate images of a vertex: this many vertices of Y nearest its current image.
    pub candidates: usize,
    /// The transport's entropic regularisation, a mean distance mismatch per anchor in units
    /// of √area(X).
    pub epsilon: f64,
    /// Sinkhorn scaling steps per round (10: Y's scaling carries over from round to round, and
    /// on the tuning half 10 gave what 50 did — TOSCA cat + horse 83 pairs 0.0363 → 0.0364,
    /// FAUST 96 pairs 0.0311 → 0.0313, pairs moved by over 0.002 either way about equally — for
    /// 0.18 s less a 5k pair).
    pub iterations: usize,
}

impl Default for BalanceOptions {
    fn default() -> Self {
        BalanceOptions {
            rounds: 8,
            candidates: 128,
            epsilon: 0.01,
            iterations: 10,
        }
    }
}

/// Largest scaling of a vertex of Y: one that no candidate list reaches keeps its scaling, one
/// that few reach cannot draw unbounded mass.
const MAX_SCALING: f32 = 1e6;

/// `map` balanced and then refined locally (module doc): `x` and `y` are each shape's distance
/// matrix (row-major, square, symmetric) and vertex weights (areas; one per vertex), `area_x`
/// X's surface area.
pub fn refine_balanced(
    (dx, weights_x): (&[f32], &[f64]),
    (dy, weights_y): (&[f32], &[f64]),
    map: Vec<u32>,
    area_x: f64,
    (local, options): (LocalRefineOptions, BalanceOptions),
) -> Vec<u32> {
    let (nx, ny) = (weights_x.len(), weights_y.len());
    let refiner = LocalRefiner::new(Pair::new(dx, nx, dy, ny), local);
    let balanced = balance(&refiner, map, (weights_x, weights_y), area_x, options);
    refiner.refine(balanced, false)
}

/// `map` balanced (module doc) with the local refinement's anchors and neighbourhoods, X's and
/// Y's vertex weights (any positive scale; each is normalised) and X's area; the local
/// refinement is the caller's to run after it.
pub(crate) fn balance(
    local: &LocalRefiner<'_>,
    mut map: Vec<u32>,
    (weights_x, weights_y): (&[f64], &[f64]),
    area_x: f64,
    options: BalanceOptions,
) -> Vec<u32> {
    let (nx, ny) = (weights_x.len(), weights_y.len());
    assert_eq!(map.len(), nx, "one image per vertex of X");
    let count = options.candidates;
    if options.rounds == 0 || count == 0 || options.epsilon <= 0.0 {
        return map;
    }
    let normalised = |w: &[f64]| {
        let total: f64 = w.iter().sum();
        w.iter().map(|v| (v / total) as f32).collect::<Vec<f32>>()
    };
    let (a, b) = (normalised(weights_x), normalised(weights_y));
    let unit = options.epsilon * area_x.sqrt() * local.terms() as f64;
    let mut v = vec![1.0f32; ny];
    for round in 0..options.rounds {
        let started = std::time::Instant::now();
        let (candidates, costs) = local.candidate_costs(&map, count);
        let costed = started.elapsed().as_secs_f64();
        if candidates.is_empty() {
            return map;
        }
        let width = candidates.len() / nx;
        // The kernel exp(−(C − min_q C)/ε) per row: its largest entry is 1.
        let kernel: Vec<f32> = costs
            .par_chunks_exact(width)
            .flat_map_iter(|row| {
                let least = row.iter().copied().fold(f32::INFINITY, f32::min);
                row.iter()
                    .map(move |&c| (-(f64::from(c - least)) / unit).exp() as f32)
            })
            .collect();
        // The kernel's entries by the vertex of Y they name, with their rows.
        let by_column = Columns::new(&candidates, ny, width);
        let kernel_by_column: Vec<f32> = by_column
            .entries
            .par_iter()
            .map(|&e| kernel[e as usize])
            .collect();
        let mut u = vec![0.0f32; nx];
        for _ in 0..options.iterations {
            // Four rows (columns) side by side: each sum is one chain of additions, which
            // their latency bounds, not their count.
            u.par_chunks_mut(SIDE_BY_SIDE)
                .zip(kernel.par_chunks(SIDE_BY_SIDE * width))
                .zip(candidates.par_chunks(SIDE_BY_SIDE * width))
                .zip(a.par_chunks(SIDE_BY_SIDE))
                .for_each(|(((u, k), q), a)| {
                    let spans: [_; SIDE_BY_SIDE] =
                        std::array::from_fn(|i| i * width..(i + 1) * width);
                    let sums = scaled_sums(k, q, &spans[..u.len()], &v);
                    for ((u, &a), s) in u.iter_mut().zip(a).zip(sums) {
                        *u = a / s.max(f32::MIN_POSITIVE);
                    }
                });
            v.par_chunks_mut(SIDE_BY_SIDE)
                .enumerate()
                .zip(b.par_chunks(SIDE_BY_SIDE))
                .for_each(|((g, v), b)| {
                    // A short last group's lanes past its end stay empty (and are dropped).
                    let spans: [_; SIDE_BY_SIDE] = std::array::from_fn(|i| {
                        if i < v.len() {
                            by_column.span(g * SIDE_BY_SIDE + i)
                        } else {
                            0..0
                        }
                    });
                    let columns =
                        scaled_sums(&kernel_by_column, &by_column.rows, &spans[..v.len()], &u);
                    for ((v, &b), column) in v.iter_mut().zip(b).zip(columns) {
                        if column > 0.0 {
                            *v = (b / column).min(MAX_SCALING);
                        }
                    }
                });
        }
        let next: Vec<u32> = kernel
            .par_chunks_exact(width)
            .zip(candidates.par_chunks_exact(width))
            .map(|(k, q)| {
                let mut best = (f32::NEG_INFINITY, q[0]);
                for (&k, &q) in k.iter().zip(q) {
                    let mass = k * v[q as usize];
                    if mass > best.0 {
                        best = (mass, q);
                    }
                }
                best.1
            })
            .collect();
        let changed = next.iter().zip(&map).filter(|(a, b)| a != b).count();
        let seconds = started.elapsed().as_secs_f64();
        tracing::debug!(round, changed, costed, seconds, "balanced refinement");
        map = next;
    }
    map
}

/// Sums [`scaled_sums`] computes side by side.
const SIDE_BY_SIDE: usize = 4;

/// For each of `spans` (at most [`SIDE_BY_SIDE`]) of `weights` and `indices`, Σ weights[e] ·
/// scale[indices[e]] over the span, summed in order from −0 as `sum` sums it (the same value);
/// the spans' sums side by side as long as all last, then each to its end.
#[inline]
fn scaled_sums(
    weights: &[f32],
    indices: &[u32],
    spans: &[std::ops::Range<usize>],
    scale: &[f32],
) -> [f32; SIDE_BY_SIDE] {
    let mut sums = [-0.0f32; SIDE_BY_SIDE];
    let term = |e: usize| weights[e] * scale[indices[e] as usize];
    if let Ok(spans) = <&[std::ops::Range<usize>; SIDE_BY_SIDE]>::try_from(spans) {
        let common = spans.iter().map(|s| s.len()).min().unwrap_or(0);
        for j in 0..common {
            for (sum, span) in sums.iter_mut().zip(spans) {
                *sum += term(span.start + j);
            }
        }
        for (sum, span) in sums.iter_mut().zip(spans) {
            for e in span.start + common..span.end {
                *sum += term(e);
            }
        }
        return sums;
    }
    for (sum, span) in sums.iter_mut().zip(spans) {
        for e in span.clone() {
            *sum += term(e);
        }
    }
    sums
}

/// Rows of the candidate table per block of [`Columns::new`]'s counting sort.
const COLUMN_BLOCK_ROWS: usize = 512;

/// The entries vector of [`Columns::new`] shared by its blocks, which write disjoint slots.
struct SharedSlots(*mut u32);

// SAFETY: only written through by `Columns::new`'s blocks, each to its own slots, while the
// vector is borrowed mutably for the whole parallel section.
unsafe impl Sync for SharedSlots {}

/// The entries of an n_X × width candidate table by the vertex of Y they name: a table's
/// column sums as gathers, computed side by side.
struct Columns {
    /// Where each vertex of Y's entries start in `entries` (n_Y + 1).
    starts: Vec<u32>,
    /// Indices into the table, grouped by the vertex of Y they name, ascending within a group.
    entries: Vec<u32>,
    /// The row (vertex of X) of each of `entries`.
    rows: Vec<u32>,
}

impl Columns {
    /// The grouping of `table`'s entries (vertices of Y below `ny`; rows of `width`): a counting
    /// sort in parallel over blocks of rows, each block counting its entries per vertex and
    /// then placing them after those of the blocks before it (so each group stays in ascending
    /// order).
    fn new(table: &[u32], ny: usize, width: usize) -> Self {
        let blocks: Vec<&[u32]> = table.chunks(COLUMN_BLOCK_ROWS * width.max(1)).collect();
        // Per block, its entries per vertex of Y.
        let counts: Vec<Vec<u32>> = blocks
            .par_iter()
            .map(|block| {
                let mut count = vec![0u32; ny];
                for &q in *block {
                    count[q as usize] += 1;
                }
                count
            })
            .collect();
        let mut starts = vec![0u32; ny + 1];
        for count in &counts {
            for (q, &c) in count.iter().enumerate() {
                starts[q + 1] += c;
            }
        }
        for q in 0..ny {
            starts[q + 1] += starts[q];
        }
        // Where each block's entries of each vertex begin: after the earlier blocks' entries.
        let mut next: Vec<Vec<u32>> = Vec::with_capacity(blocks.len());
        let mut at = starts[..ny].to_vec();
        for count in &counts {
            next.push(at.clone());
            for (a, &c) in at.iter_mut().zip(count) {
                *a += c;
            }
        }
        let mut entries = vec![0u32; table.len()];
        let shared = SharedSlots(entries.as_mut_ptr());
        blocks
            .par_iter()
            .zip(next.par_iter_mut())
            .enumerate()
            .for_each(|(b, (block, next))| {
                let shared = &shared;
                let first = b * COLUMN_BLOCK_ROWS * width.max(1);
                for (i, &q) in block.iter().enumerate() {
                    let slot = &mut next[q as usize];
                    // SAFETY: the slots of block b for vertex q are the `counts[b][q]` slots
                    // from `next[b][q]` on, disjoint from every other block's and vertex's, and
                    // each is written once; all lie below table.len().
                    unsafe { *shared.0.add(*slot as usize) = (first + i) as u32 };
                    *slot += 1;
                }
            });
        let rows = entries.par_iter().map(|&e| e / width as u32).collect();
        Columns {
            starts,
            entries,
            rows,
        }
    }

    /// Where the entries naming vertex `q` of Y lie in `entries` and `rows`.
    fn span(&self, q: usize) -> std::ops::Range<usize> {
        self.starts[q] as usize..self.starts[q + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_group_every_entry_by_its_vertex_in_table_order() {
        // A table of more rows than a block of the counting sort, its vertices repeating
        // irregularly (some vertices of Y named by no entry).
        let (ny, width, rows) = (97, 7, 3 * COLUMN_BLOCK_ROWS + 5);
        let table: Vec<u32> = (0..rows * width)
            .map(|e| ((e * 7919 + e / 13) % (ny - 3)) as u32)
            .collect();
        let columns = Columns::new(&table, ny, width);
        let mut want: Vec<Vec<u32>> = vec![Vec::new(); ny];
        for (e, &q) in table.iter().enumerate() {
            want[q as usize].push(e as u32);
        }
        for (q, want) in want.iter().enumerate() {
            let span = columns.span(q);
            assert_eq!(&columns.entries[span.clone()], &want[..], "vertex {q}");
            let rows: Vec<u32> = want.iter().map(|&e| e / width as u32).collect();
            assert_eq!(&columns.rows[span], &rows[..], "vertex {q}");
        }
        assert_eq!(columns.starts[ny] as usize, table.len());
    }

    #[test]
    fn sums_side_by_side_are_the_sums_one_after_another() {
        // Spans of unequal lengths (one empty), fewer spans than side by side, and terms whose
        // sum depends on the order of the additions.
        let weights: Vec<f32> = (0..200)
            .map(|i| 1.0 + (i as f32 * 0.37).sin() * 1e-3)
            .collect();
        let indices: Vec<u32> = (0..200).map(|i| (i * 37 % 50) as u32).collect();
        let scale: Vec<f32> = (0..50).map(|q| 10f32.powi(q % 9 - 4)).collect();
        for spans in [
            vec![0..40, 40..41, 41..90, 90..200],
            vec![0..0, 3..60, 60..61, 100..200],
            vec![5..100, 100..199],
        ] {
            let got = scaled_sums(&weights, &indices, &spans, &scale);
            for (s, span) in got.iter().zip(&spans) {
                let want: f32 = span
                    .clone()
                    .map(|e| weights[e] * scale[indices[e] as usize])
                    .sum();
                assert_eq!(s.to_bits(), want.to_bits(), "{span:?}");
            }
        }
    }
}
