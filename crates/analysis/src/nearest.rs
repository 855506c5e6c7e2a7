//! Nearest neighbours between embeddings: exact (the brute-force result bit for bit, ties by
//! lower index) through a k-d tree over the targets (`crate::kd_tree`), queries in parallel.

use rayon::prelude::*;

use crate::embedding::Embedding;
use crate::kd_tree::{KdTree, SQUARED_EUCLIDEAN, squared_euclidean};
use crate::nearest_kernel;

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

/// [`nearest`] by brute force, |t|² − 2 q·t minimised over the targets for blocks of queries in
/// parallel (the fused kernel where the CPU has AVX2 and FMA, else matrix products): faster
/// than the k-d tree where the queries lie far from the targets' surface (a wrong sign
/// pattern's points), where the tree prunes little. Rounding can break near-ties differently
/// from [`nearest`].
pub fn nearest_dense(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    let (k, nt) = (targets.k, targets.n);
    if k == 0 || nt == 0 {
        return vec![0; queries.n];
    }
    if nearest_kernel::available() {
        return nearest_fused(queries, targets);
    }
    nearest_by_products(queries, targets)
}

/// [`nearest_dense`] through the fused kernel ([`nearest_kernel`]): the same products, summed
/// in the same order, in registers (the scores are never written out); the same images.
fn nearest_fused(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    use nearest_kernel::QUERIES;
    let k = targets.k;
    let coords: Vec<f32> = targets.coords.iter().map(|&v| v as f32).collect();
    let norms = target_norms(targets);
    let mut found = vec![0u32; queries.n];
    found
        .par_chunks_mut(QUERIES)
        .zip(queries.coords.par_chunks(QUERIES * k))
        .for_each(|(images, chunk)| {
            // The block coordinate-major, padded with zero queries (their images dropped).
            let mut block = vec![0.0f32; k * QUERIES];
            for (i, q) in chunk.chunks_exact(k).enumerate() {
                for (j, &v) in q.iter().enumerate() {
                    block[j * QUERIES + i] = v as f32;
                }
            }
            let nearest = nearest_kernel::nearest_block(&coords, &norms, k, &block);
            images.copy_from_slice(&nearest[..images.len()]);
        });
    found
}

/// Each target's squared norm, summed in f64 and rounded once to f32.
fn target_norms(targets: &Embedding) -> Vec<f32> {
    (0..targets.n)
        .map(|q| targets.point(q).iter().map(|v| v * v).sum::<f64>() as f32)
        .collect()
}

/// [`nearest_dense`] through matrix products (blocks of queries' scores against every target
/// formed, then searched): where the CPU lacks the fused kernel's instructions.
fn nearest_by_products(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
    let (k, nt) = (targets.k, targets.n);
    // f32 products: twice the speed of f64, and ample for ranking neighbours.
    let t = faer::Mat::<f32>::from_fn(nt, k, |q, j| targets.coords[q * k + j] as f32);
    let norms = target_norms(targets);
    const BLOCK: usize = 64;
    // Each worker's products kept for its next block (overwritten, never read first).
    queries
        .coords
        .par_chunks(BLOCK * k)
        .map_init(
            || faer::Mat::<f32>::zeros(nt, BLOCK),
            |products, chunk| {
                let b = chunk.len() / k;
                let qt = faer::Mat::<f32>::from_fn(k, b, |j, i| chunk[i * k + j] as f32);
                let mut s = products.as_mut().subcols_mut(0, b);
                faer::linalg::matmul::matmul(
                    &mut s,
                    faer::Accum::Replace,
                    &t,
                    &qt,
                    -2.0,
                    faer::Par::Seq,
                );
                (0..b)
                    .map(|i| {
                        let column = s
                            .as_ref()
                            .col(i)
                            .try_as_col_major()
                            .expect("contiguous column");
                        argmin_sum_native(&norms, column.as_slice())
                    })
                    .collect::<Vec<u32>>()
            },
        )
        .flatten_iter()
        .collect()
}

/// For each of `patterns` (a weight per coordinate: ±1, or 0 where the targets' coordinate is
/// 0 too), the nearest target of every query weighted by it (`queries.flipped(pattern)`), as
/// [`nearest_dense`] would find it up to rounding: `result[pattern][query]`. The queries go in
/// blocks that stay in cache; each block's scores |t|² − 2 Σ_j w_j q_j t_j are computed in full
/// for the first pattern and updated for the coordinates whose weight changed for each next one
/// (patterns of a sign search differ in a few signs), not recomputed.
pub fn nearest_under_patterns(
    queries: &Embedding,
    targets: &Embedding,
    patterns: &[Vec<f64>],
) -> Vec<Vec<u32>> {
    assert_eq!(queries.k, targets.k, "embeddings of different dimension");
    let (k, nt, nq) = (targets.k, targets.n, queries.n);
    let mut result = vec![vec![0u32; nq]; patterns.len()];
    if k == 0 || nt == 0 || nq == 0 || patterns.is_empty() {
        return result;
    }
    assert!(
        patterns.iter().all(|w| w.len() == k),
        "a pattern per coordinate"
    );
    // Targets coordinate-major (one coordinate of every target contiguous) and their norms.
    let columns: Vec<Vec<f32>> = (0..k)
        .map(|j| (0..nt).map(|t| targets.point(t)[j] as f32).collect())
        .collect();
    let norms: Vec<f32> = (0..nt)
        .map(|t| targets.point(t).iter().map(|v| v * v).sum::<f64>() as f32)
        .collect();
    let zeros = vec![0.0f32; nt];
    // Patterns in Gray-code order of their negative signs: where they are every pattern of a
    // few free signs, each differs from the one before in one sign (one update, not two on
    // average in counting order).
    let mut order: Vec<usize> = (0..patterns.len()).collect();
    order.sort_by_key(|&i| gray_rank(&patterns[i]));
    let ordered: Vec<&[f64]> = order.iter().map(|&i| patterns[i].as_slice()).collect();
    const BLOCK: usize = 16;
    let blocks: Vec<Vec<u32>> = queries
        .coords
        .par_chunks(BLOCK * k)
        .map(|chunk| pattern_block(chunk, k, &columns, &norms, &zeros, &ordered))
        .collect();
    for (block, images) in blocks.iter().enumerate() {
        let b = images.len() / patterns.len();
        for (t, &pattern) in order.iter().enumerate() {
            result[pattern][block * BLOCK..block * BLOCK + b]
                .copy_from_slice(&images[t * b..(t + 1) * b]);
        }
    }
    result
}

/// One block of queries' images under every pattern ([`nearest_under_patterns`]),
/// pattern-major: `patterns.len()` × the block's queries. Compiled for AVX2 where the CPU has
/// it (wider lanes, the same arithmetic: the same images bit for bit).
fn pattern_block(
    chunk: &[f64],
    k: usize,
    columns: &[Vec<f32>],
    norms: &[f32],
    zeros: &[f32],
    patterns: &[&[f64]],
) -> Vec<u32> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { pattern_block_avx2(chunk, k, columns, norms, zeros, patterns) };
    }
    pattern_block_generic::<false>(chunk, k, columns, norms, zeros, patterns)
}

/// [`pattern_block_generic`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pattern_block_avx2(
    chunk: &[f64],
    k: usize,
    columns: &[Vec<f32>],
    norms: &[f32],
    zeros: &[f32],
    patterns: &[&[f64]],
) -> Vec<u32> {
    pattern_block_generic::<true>(chunk, k, columns, norms, zeros, patterns)
}

/// [`pattern_block`] for any CPU (inlined into each compiled variant); `AVX2` only where the
/// CPU has it (the fused update then runs [`add_scaled_least_avx2`]).
#[inline(always)]
fn pattern_block_generic<const AVX2: bool>(
    chunk: &[f64],
    k: usize,
    columns: &[Vec<f32>],
    norms: &[f32],
    zeros: &[f32],
    patterns: &[&[f64]],
) -> Vec<u32> {
    let nt = norms.len();
    let b = chunk.len() / k;
    let mut scores = vec![0.0f32; b * nt];
    let mut images = Vec::with_capacity(patterns.len() * b);
    let mut previous: Option<&[f64]> = None;
    for &pattern in patterns {
        // The coordinates whose term changes from the pattern before (all for the first).
        let changed: Vec<usize> = (0..k)
            .filter(|&j| previous.is_none_or(|before| pattern[j] != before[j]))
            .collect();
        for (i, row) in scores.chunks_exact_mut(nt).enumerate() {
            let q = &chunk[i * k..(i + 1) * k];
            let weight = |j: usize| match previous {
                None => -2.0 * pattern[j] * q[j],
                Some(before) => -2.0 * (pattern[j] - before[j]) * q[j],
            } as f32;
            if previous.is_none() {
                row.copy_from_slice(norms);
            }
            // Each changed term added, the last in one pass with the search for the least.
            images.push(match changed.split_last() {
                Some((&last, rest)) => {
                    for &j in rest {
                        add_scaled(row, weight(j), &columns[j]);
                    }
                    add_scaled_argmin::<AVX2>(row, weight(last), &columns[last])
                }
                None => argmin_sum(row, zeros),
            });
        }
        previous = Some(pattern);
    }
    images
}

/// The rank in the reflected Gray code of the number whose bit j is set where `pattern[j]` < 0
/// (the first 64 coordinates).
fn gray_rank(pattern: &[f64]) -> u64 {
    let code = pattern
        .iter()
        .take(64)
        .enumerate()
        .filter(|(_, w)| **w < 0.0)
        .fold(0u64, |c, (j, _)| c | (1 << j));
    let (mut rank, mut shifted) = (code, code >> 1);
    while shifted != 0 {
        rank ^= shifted;
        shifted >>= 1;
    }
    rank
}

/// row += a · column, element by element.
#[inline(always)]
fn add_scaled(row: &mut [f32], a: f32, column: &[f32]) {
    for (r, &c) in row.iter_mut().zip(column) {
        *r += a * c;
    }
}

/// [`argmin_sum`] compiled for AVX2 where the CPU has it (the same index).
fn argmin_sum_native(a: &[f32], b: &[f32]) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        return unsafe { argmin_sum_avx2(a, b) };
    }
    argmin_sum(a, b)
}

/// [`argmin_sum`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn argmin_sum_avx2(a: &[f32], b: &[f32]) -> u32 {
    argmin_sum(a, b)
}

/// The first index of the smallest a[i] + b[i]: the minimum of each block of [`BLOCK_SUMS`]
/// sums over eight lanes (which the compiler vectorises), then the first index reaching the
/// overall minimum, looked for in the first block that holds it only.
#[inline(always)]
fn argmin_sum(a: &[f32], b: &[f32]) -> u32 {
    const LANES: usize = 8;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let min = |v: &[f32]| {
        v.iter()
            .fold(f32::INFINITY, |m, &v| if v < m { v } else { m })
    };
    // The overall minimum and the first block reaching it (a later block takes its place only
    // with a smaller minimum).
    let (mut m, mut block) = (f32::INFINITY, None);
    for (i, (x, y)) in a.chunks(BLOCK_SUMS).zip(b.chunks(BLOCK_SUMS)).enumerate() {
        let mut lanes = [f32::INFINITY; LANES];
        let whole = x.len() / LANES * LANES;
        for (x, y) in x[..whole]
            .chunks_exact(LANES)
            .zip(y[..whole].chunks_exact(LANES))
        {
            for l in 0..LANES {
                let d = x[l] + y[l];
                lanes[l] = if d < lanes[l] { d } else { lanes[l] };
            }
        }
        let mut least = min(&lanes);
        for (p, q) in x[whole..].iter().zip(&y[whole..]) {
            least = least.min(p + q);
        }
        if least < m || (block.is_none() && least <= m) {
            (m, block) = (least, Some(i));
        }
    }
    let Some(block) = block else {
        return 0;
    };
    let from = block * BLOCK_SUMS;
    (from..n.min(from + BLOCK_SUMS))
        .find(|&i| a[i] + b[i] <= m)
        .unwrap_or(0) as u32
}

/// Sums per block in [`argmin_sum`].
const BLOCK_SUMS: usize = 64;

/// row += a · column, then [`argmin_sum`] of the result (with zeros): the same values and the
/// same index (−0 and +0 compare equal), in one pass over the row. `AVX2` only where the CPU
/// has it: the whole chunks then go through [`add_scaled_least_avx2`] (the compiler left the
/// plain loop's sums scalar inside the pattern kernel).
#[inline(always)]
fn add_scaled_argmin<const AVX2: bool>(row: &mut [f32], a: f32, column: &[f32]) -> u32 {
    let n = row.len().min(column.len());
    let (row, column) = (&mut row[..n], &column[..n]);
    assert!(n / ARGMIN_LANES < 1 << 24, "chunk numbers exact in f32");
    let mut least = Least::default();
    let whole = n / ARGMIN_LANES * ARGMIN_LANES;
    let (body, tail) = row.split_at_mut(whole);
    #[cfg(target_arch = "x86_64")]
    if AVX2 {
        // SAFETY: AVX2 is set only where the CPU has it (`pattern_block_avx2`, and the tests
        // after checking).
        unsafe { add_scaled_least_avx2(body, a, &column[..whole], &mut least) };
    }
    if !(AVX2 && cfg!(target_arch = "x86_64")) {
        for (chunk, (r, c)) in body
            .chunks_exact_mut(ARGMIN_LANES)
            .zip(column.chunks_exact(ARGMIN_LANES))
            .enumerate()
        {
            let mut sums = [0.0f32; ARGMIN_LANES];
            for l in 0..ARGMIN_LANES {
                sums[l] = r[l] + a * c[l];
                r[l] = sums[l];
            }
            least.update(chunk as u32, sums);
        }
    }
    for (r, &c) in tail.iter_mut().zip(&column[whole..]) {
        *r += a * c;
    }
    least.first(whole, tail.iter().copied())
}

/// [`add_scaled_argmin`]'s whole chunks (`body`, a multiple of [`ARGMIN_LANES`] long, as long
/// as `column`) in AVX2 intrinsics, `least` updated as [`Least::update`] does: the same
/// product and sum (no fused multiply-add) and the same ordered comparison, two vectors of 8
/// lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn add_scaled_least_avx2(body: &mut [f32], a: f32, column: &[f32], least: &mut Least) {
    use std::arch::x86_64::{
        _CMP_LT_OQ, _mm256_add_ps, _mm256_blendv_ps, _mm256_cmp_ps, _mm256_loadu_ps, _mm256_mul_ps,
        _mm256_set1_ps, _mm256_storeu_ps,
    };
    const _: () = assert!(ARGMIN_LANES == 16, "two vectors of 8 lanes");
    assert!(
        body.len().is_multiple_of(ARGMIN_LANES) && column.len() == body.len(),
        "whole chunks, one column entry per row entry"
    );
    let scale = _mm256_set1_ps(a);
    // SAFETY: every load and store below is of 8 floats inside `body`, `column` or `least`'s
    // arrays (16 floats each): chunk i covers [16 i, 16 i + 16) of `body` and `column`, whose
    // lengths are whole multiples of 16 (asserted above).
    unsafe {
        let (values, chunks) = (least.values.as_mut_ptr(), least.chunks.as_mut_ptr());
        let mut v = [_mm256_loadu_ps(values), _mm256_loadu_ps(values.add(8))];
        let mut c = [_mm256_loadu_ps(chunks), _mm256_loadu_ps(chunks.add(8))];
        for i in 0..body.len() / ARGMIN_LANES {
            let (r, col) = (body.as_mut_ptr().add(i * 16), column.as_ptr().add(i * 16));
            let at = _mm256_set1_ps(i as f32);
            for h in 0..2 {
                let sum = _mm256_add_ps(
                    _mm256_loadu_ps(r.add(8 * h)),
                    _mm256_mul_ps(scale, _mm256_loadu_ps(col.add(8 * h))),
                );
                _mm256_storeu_ps(r.add(8 * h), sum);
                let below = _mm256_cmp_ps::<_CMP_LT_OQ>(sum, v[h]);
                v[h] = _mm256_blendv_ps(v[h], sum, below);
                c[h] = _mm256_blendv_ps(c[h], at, below);
            }
        }
        _mm256_storeu_ps(values, v[0]);
        _mm256_storeu_ps(values.add(8), v[1]);
        _mm256_storeu_ps(chunks, c[0]);
        _mm256_storeu_ps(chunks.add(8), c[1]);
    }
}

/// Lanes of [`add_scaled_argmin`]: two 256-bit vectors (two independent chains).
const ARGMIN_LANES: usize = 16;

/// Per lane of [`add_scaled_argmin`], the least value seen and the first chunk where it was
/// seen (as an f32, exact below 2^24 chunks: a float select vectorises where an integer one
/// did not).
struct Least {
    values: [f32; ARGMIN_LANES],
    chunks: [f32; ARGMIN_LANES],
}

impl Default for Least {
    fn default() -> Self {
        Least {
            values: [f32::INFINITY; ARGMIN_LANES],
            chunks: [0.0; ARGMIN_LANES],
        }
    }
}

impl Least {
    /// Chunk `chunk`'s values, one per lane: a lane takes a value only below its least.
    #[inline(always)]
    fn update(&mut self, chunk: u32, values: [f32; ARGMIN_LANES]) {
        let chunk = chunk as f32;
        for l in 0..ARGMIN_LANES {
            let below = values[l] < self.values[l];
            self.values[l] = if below { values[l] } else { self.values[l] };
            self.chunks[l] = if below { chunk } else { self.chunks[l] };
        }
    }

    /// The first index of the least value over the lanes' chunks and then `tail` (the values
    /// from index `whole` on); 0 where no value is below infinity (no index is below 0).
    #[inline(always)]
    fn first(&self, whole: usize, tail: impl Iterator<Item = f32>) -> u32 {
        let mut best = (f32::INFINITY, 0usize);
        for l in 0..ARGMIN_LANES {
            let index = self.chunks[l] as usize * ARGMIN_LANES + l;
            let v = self.values[l];
            if v < best.0 || (v == best.0 && index < best.1) {
                best = (v, index);
            }
        }
        for (i, v) in tail.enumerate() {
            if v < best.0 {
                best = (v, whole + i);
            }
        }
        best.1 as u32
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// n points of a wavy surface patch in k dimensions (deterministic).
    fn cloud(n: usize, k: usize, phase: f64) -> Embedding {
        let coords = (0..n * k)
            .map(|i| {
                let (p, j) = ((i / k) as f64, (i % k) as f64);
                (p * 0.37 + j * 1.3 + phase).sin() * (1.0 + 0.1 * j) + 0.01 * (p * 7.1).cos()
            })
            .collect();
        Embedding { n, k, coords }
    }

    #[test]
    fn patterns_find_the_neighbours_of_the_flipped_queries() {
        let (k, targets, queries) = (6, cloud(500, 6, 0.0), cloud(70, 6, 0.4));
        // Every sign pattern of coordinates 1, 2, 4, then some with coordinate 3 left out of
        // queries and targets alike.
        let mut patterns: Vec<Vec<f64>> = (0..8u32)
            .map(|bits| {
                let mut w = vec![1.0; k];
                for (b, j) in [1, 2, 4].into_iter().enumerate() {
                    if bits & (1 << b) != 0 {
                        w[j] = -1.0;
                    }
                }
                w
            })
            .collect();
        let found = nearest_under_patterns(&queries, &targets, &patterns);
        for (w, images) in patterns.iter().zip(&found) {
            let dense = nearest_dense(&queries.flipped(w), &targets);
            let same = dense.iter().zip(images).filter(|(a, b)| a == b).count();
            assert!(same >= 68, "{same} of 70 as the dense search finds them");
        }
        let keep = [1.0, 1.0, 1.0, 0.0, 1.0, 1.0];
        let kept = targets.flipped(&keep);
        for w in &mut patterns {
            w[3] = 0.0;
        }
        let found = nearest_under_patterns(&queries, &kept, &patterns);
        for (w, images) in patterns.iter().zip(&found) {
            let dense = nearest_dense(&queries.flipped(w), &kept);
            let same = dense.iter().zip(images).filter(|(a, b)| a == b).count();
            assert!(same >= 68, "left out: {same} of 70");
        }
    }

    #[test]
    fn patterns_in_gray_order_differ_from_the_one_before_in_one_sign() {
        let patterns: Vec<Vec<f64>> = (0..16u32)
            .map(|bits| {
                (0..4)
                    .map(|j| if bits & (1 << j) != 0 { -1.0 } else { 1.0 })
                    .collect()
            })
            .collect();
        let mut order: Vec<&Vec<f64>> = patterns.iter().collect();
        order.sort_by_key(|p| gray_rank(p));
        for w in order.windows(2) {
            let changed = w[0].iter().zip(w[1]).filter(|(a, b)| a != b).count();
            assert_eq!(changed, 1, "{:?} → {:?}", w[0], w[1]);
        }
    }

    #[test]
    fn argmin_sum_finds_the_first_smallest_sum() {
        // Sums with repeated minima at several positions and lengths off the lane count.
        for n in [1, 7, 8, 9, 31, 64, 100] {
            for step in [3, 5, 7] {
                let a: Vec<f32> = (0..n).map(|i| ((i * step) % 11) as f32).collect();
                let b: Vec<f32> = (0..n).map(|i| ((i * 3) % 4) as f32).collect();
                let sums: Vec<f32> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
                let m = sums.iter().copied().fold(f32::INFINITY, f32::min);
                let want = sums.iter().position(|&v| v == m).unwrap() as u32;
                assert_eq!(argmin_sum(&a, &b), want, "n {n}, step {step}");
            }
        }
        assert_eq!(argmin_sum(&[], &[]), 0);
    }

    /// Whether this CPU has AVX2 (never on other architectures).
    fn avx2_here() -> bool {
        #[cfg(target_arch = "x86_64")]
        return std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    #[test]
    fn the_fused_update_finds_what_the_update_then_the_search_finds() {
        // Rows with repeated minima (in several lanes and chunks, and in the tail), lengths off
        // the lane count, and signed zeros.
        for n in [0, 1, 15, 16, 17, 33, 64, 100, 1024] {
            for step in [3, 5, 7] {
                let row: Vec<f32> = (0..n).map(|i| ((i * step) % 13) as f32).collect();
                let column: Vec<f32> = (0..n).map(|i| ((i * 3) % 4) as f32 - 1.5).collect();
                for a in [0.0f32, -0.0, 2.0, -4.0] {
                    let mut want = row.clone();
                    add_scaled(&mut want, a, &column);
                    let index = argmin_sum(&want, &vec![0.0; n]);
                    // Both variants: the plain loop, and the AVX2 one where the CPU has it.
                    let avx2 = avx2_here();
                    for intrinsics in [false, true].into_iter().filter(|&v| !v || avx2) {
                        let mut got = row.clone();
                        let found = if intrinsics {
                            add_scaled_argmin::<true>(&mut got, a, &column)
                        } else {
                            add_scaled_argmin::<false>(&mut got, a, &column)
                        };
                        assert_eq!(found, index, "n {n} a {a} intrinsics {intrinsics}");
                        assert_eq!(got, want, "n {n}, step {step}, a {a}");
                    }
                }
            }
        }
    }

    /// The fused kernel's arithmetic, one score at a time: the product summed over the
    /// coordinates in order by f32 fused multiply-adds from 0, then the norm minus twice it in
    /// one rounding; the first least.
    fn nearest_one_score_at_a_time(queries: &Embedding, targets: &Embedding) -> Vec<u32> {
        let norms = target_norms(targets);
        (0..queries.n)
            .map(|p| {
                let q: Vec<f32> = queries.point(p).iter().map(|&v| v as f32).collect();
                let mut best = (f32::INFINITY, 0u32);
                for (t, &norm) in norms.iter().enumerate() {
                    let product = targets
                        .point(t)
                        .iter()
                        .zip(&q)
                        .fold(0.0f32, |a, (&c, &qj)| (c as f32).mul_add(qj, a));
                    let score = product.mul_add(-2.0, norm);
                    if score < best.0 {
                        best = (score, t as u32);
                    }
                }
                best.1
            })
            .collect()
    }

    #[test]
    fn the_fused_kernel_finds_what_the_products_then_the_search_find() {
        if !nearest_kernel::available() {
            eprintln!("no AVX2 and FMA here: the fused kernel is not used");
            return;
        }
        // Dimensions and counts off the kernel's blocks (16 queries, 4 targets), points of
        // several scales, and targets repeated within a group of four and across groups (exact
        // ties: the first index wins).
        for k in [1, 2, 3, 5, 8, 12, 17, 24, 33] {
            for (nt, nq) in [(1, 1), (3, 15), (4, 16), (61, 17), (700, 300)] {
                let mut targets = cloud(nt, k, 0.0);
                for (i, v) in targets.coords.iter_mut().enumerate() {
                    *v *= 1.0 + (i % 7) as f64 * 10.0;
                }
                if nt > 10 {
                    let first: Vec<f64> = targets.point(2).to_vec();
                    targets.coords[9 * k..10 * k].copy_from_slice(&first);
                    // And one within a group of four.
                    targets.coords[3 * k..4 * k].copy_from_slice(&first);
                }
                let mut queries = cloud(nq, k, 0.4);
                if nt > 10 && nq > 10 {
                    // A query on the repeated target: the first of the three ties.
                    let on: Vec<f64> = targets.point(2).to_vec();
                    queries.coords[5 * k..6 * k].copy_from_slice(&on);
                }
                let fused = nearest_fused(&queries, &targets);
                let scalar = nearest_one_score_at_a_time(&queries, &targets);
                assert_eq!(fused, scalar, "k {k}, {nt} targets, {nq} queries");
                // The product kernels sum as the fused one does (bit for bit on this project's
                // machines; a kernel summing otherwise may break a near-tie the other way).
                let products = nearest_by_products(&queries, &targets);
                let same = fused.iter().zip(&products).filter(|(a, b)| a == b).count();
                assert!(
                    same * 100 >= 99 * nq,
                    "k {k}: {same} of {nq} as the products find"
                );
                if nt > 10 && nq > 10 {
                    assert_eq!(fused[5], 2, "k {k}: the first of equal targets");
                }
            }
        }
    }

    #[test]
    fn dense_search_finds_the_brute_force_neighbours() {
        for k in [1, 3, 10, 25] {
            let targets = cloud(700, k, 0.0);
            let queries = cloud(300, k, 0.4);
            let exact = nearest_brute_force(&queries, &targets);
            let dense = nearest_dense(&queries, &targets);
            // f32 products may break a near-tie the other way: the neighbour found must be as
            // near as the exact one up to rounding.
            for (p, (&a, &b)) in exact.iter().zip(&dense).enumerate() {
                let d = |q: u32| {
                    crate::kd_tree::squared_euclidean(
                        queries.point(p),
                        targets.point(q as usize),
                        f64::INFINITY,
                    )
                };
                assert!(
                    d(b) <= d(a) + 1e-5 * (1.0 + d(a)),
                    "k {k}, point {p}: {a} vs {b}"
                );
            }
            // In one dimension neighbours nearly tie often; from three on, f32 rarely matters.
            let same = exact.iter().zip(&dense).filter(|(a, b)| a == b).count();
            assert!(k < 3 || same >= 295, "k {k}: only {same} of 300 identical");
        }
        assert_eq!(
            nearest_dense(&cloud(5, 2, 0.0), &cloud(0, 2, 0.0)),
            vec![0; 5]
        );
    }
}
