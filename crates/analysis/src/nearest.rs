//! Nearest neighbours between embeddings: exact, brute force over all points in parallel
//! (O(n·m·k): 0.1 s for 5k × 5k in 10 dimensions here), deterministic (ties by lower index).

use rayon::prelude::*;

use crate::embedding::Embedding;

/// For every point of `queries`, the index of its nearest point in `targets` (same dimension).
pub fn nearest(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    (0..queries.n)
        .into_par_iter()
        .map(|p| {
            let x = queries.point(p);
            let mut best = (f64::INFINITY, 0u32);
            for q in 0..targets.n {
                let y = targets.point(q);
                let d: f64 = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum();
                if d < best.0 {
                    best = (d, q as u32);
                }
            }
            best.1
        })
        .collect()
}
