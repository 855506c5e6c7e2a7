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
//! candidates entries (5k × 64: a few tens of milliseconds).

use rayon::prelude::*;

use crate::local_refine::LocalRefiner;

/// Settings of the balanced refinement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BalanceOptions {
    /// Rounds of transport (0: no balanced refinement).
    pub rounds: usize,
    /// Candidate images of a vertex: this many vertices of Y nearest its current image.
    pub candidates: usize,
    /// The transport's entropic regularisation, a mean distance mismatch per anchor in units
    /// of √area(X).
    pub epsilon: f64,
    /// Sinkhorn scaling steps per round.
    pub iterations: usize,
}

impl Default for BalanceOptions {
    fn default() -> Self {
        BalanceOptions {
            rounds: 6,
            candidates: 64,
            epsilon: 0.02,
            iterations: 50,
        }
    }
}

/// Largest scaling of a vertex of Y: one that no candidate list reaches keeps its scaling, one
/// that few reach cannot draw unbounded mass.
const MAX_SCALING: f64 = 1e6;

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
        w.iter().map(|v| v / total).collect::<Vec<f64>>()
    };
    let (a, b) = (normalised(weights_x), normalised(weights_y));
    let unit = options.epsilon * area_x.sqrt() * local.terms() as f64;
    let mut v = vec![1.0f64; ny];
    for round in 0..options.rounds {
        let (candidates, costs) = local.candidate_costs(&map, count);
        if candidates.is_empty() {
            return map;
        }
        let width = candidates.len() / nx;
        // The kernel exp(−(C − min_q C)/ε) per row: its largest entry is 1.
        let kernel: Vec<f64> = costs
            .par_chunks_exact(width)
            .flat_map_iter(|row| {
                let least = row.iter().copied().fold(f32::INFINITY, f32::min);
                row.iter()
                    .map(move |&c| (-(f64::from(c - least)) / unit).exp())
            })
            .collect();
        let mut u = vec![0.0f64; nx];
        for _ in 0..options.iterations {
            u.par_iter_mut()
                .zip(kernel.par_chunks_exact(width))
                .zip(candidates.par_chunks_exact(width))
                .zip(&a)
                .for_each(|(((u, k), q), &a)| {
                    let s: f64 = k.iter().zip(q).map(|(k, &q)| k * v[q as usize]).sum();
                    *u = a / s.max(f64::MIN_POSITIVE);
                });
            let mut column = vec![0.0f64; ny];
            for ((k, q), &u) in kernel
                .chunks_exact(width)
                .zip(candidates.chunks_exact(width))
                .zip(&u)
            {
                for (k, &q) in k.iter().zip(q) {
                    column[q as usize] += k * u;
                }
            }
            for ((v, c), &b) in v.iter_mut().zip(&column).zip(&b) {
                if *c > 0.0 {
                    *v = (b / c).min(MAX_SCALING);
                }
            }
        }
        let next: Vec<u32> = kernel
            .par_chunks_exact(width)
            .zip(candidates.par_chunks_exact(width))
            .map(|(k, q)| {
                let mut best = (f64::NEG_INFINITY, q[0]);
                for (k, &q) in k.iter().zip(q) {
                    let mass = k * v[q as usize];
                    if mass > best.0 {
                        best = (mass, q);
                    }
                }
                best.1
            })
            .collect();
        let changed = next.iter().zip(&map).filter(|(a, b)| a != b).count();
        tracing::debug!(round, changed, "balanced refinement");
        map = next;
    }
    map
}
