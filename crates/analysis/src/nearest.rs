//! Nearest neighbours between embeddings: exact (the brute-force result bit for bit, ties by
//! lower index) through a k-d tree over the targets ([`crate::kd_tree`]), queries in parallel.

use rayon::prelude::*;

use crate::embedding::Embedding;
use crate::kd_tree::{KdTree, SQUARED_EUCLIDEAN, squared_euclidean};

/// For every point of `queries`, the index of its nearest point in `targets` (same dimension).
pub fn nearest(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    nearest_in(&Targets::new(targets), queries)
}

/// Targets indexed once for several [`nearest_in`] searches.
pub struct Targets<'a> {
    k: usize,
    tree: Option<KdTree<'a, f64>>,
}

impl<'a> Targets<'a> {
    /// The k-d tree over the points of `targets`.
    pub fn new(targets: &'a Embedding) -> Self {
        let tree = (targets.n > 0 && targets.k > 0)
            .then(|| KdTree::new(&targets.coords, targets.k, SQUARED_EUCLIDEAN));
        Targets { k: targets.k, tree }
    }
}

/// [`nearest`] into targets already indexed.
pub fn nearest_in(targets: &Targets<'_>, queries: &Embedding) -> Vec<u32> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    let Some(tree) = &targets.tree else {
        return vec![0; queries.n];
    };
    (0..queries.n)
        .into_par_iter()
        .map(|p| tree.nearest(queries.point(p)))
        .collect()
}

/// [`nearest`] by brute force through matrix products, |t|² − 2 q·t minimised over the targets
/// for blocks of queries in parallel: faster than the k-d tree where the queries lie far from
/// the targets' surface (a wrong sign pattern's points), where the tree prunes little. Rounding
/// can break near-ties differently from [`nearest`].
pub fn nearest_dense(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    let (k, nt) = (targets.k, targets.n);
    if k == 0 || nt == 0 {
        return vec![0; queries.n];
    }
    let t = faer::Mat::<f64>::from_fn(nt, k, |q, j| targets.coords[q * k + j]);
    let norms: Vec<f64> = (0..nt)
        .map(|q| targets.point(q).iter().map(|v| v * v).sum())
        .collect();
    const BLOCK: usize = 64;
    queries
        .coords
        .par_chunks(BLOCK * k)
        .flat_map_iter(|chunk| {
            let b = chunk.len() / k;
            let qt = faer::Mat::<f64>::from_fn(k, b, |j, i| chunk[i * k + j]);
            let mut s = faer::Mat::<f64>::zeros(nt, b);
            faer::linalg::matmul::matmul(
                &mut s,
                faer::Accum::Replace,
                &t,
                &qt,
                -2.0,
                faer::Par::Seq,
            );
            let norms = &norms;
            (0..b).map(move |i| {
                let column = s.col(i);
                let mut best = (f64::INFINITY, 0u32);
                for q in 0..nt {
                    let d = norms[q] + column[q];
                    if d < best.0 {
                        best = (d, q as u32);
                    }
                }
                best.1
            })
        })
        .collect()
}

/// The brute-force search over every target (ties by lower index): the baseline [`nearest`] is
/// tested and benchmarked against.
pub fn nearest_brute_force(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    (0..queries.n)
        .into_par_iter()
        .map(|p| {
            let x = queries.point(p);
            let mut best = (f64::INFINITY, 0u32);
            for q in 0..targets.n {
                let d = squared_euclidean(x, targets.point(q), f64::INFINITY);
                if d < best.0 {
                    best = (d, q as u32);
                }
            }
            best.1
        })
        .collect()
}
