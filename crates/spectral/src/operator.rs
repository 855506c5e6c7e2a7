//! The distance matrix as a linear operator for faer's Krylov eigensolver: it reads the f32
//! matrix in place (no second n² copy, no f64 copy) and applies one of the kernels of D_g.
//!
//! The product is bound by memory traffic (each Krylov step streams the matrix once), so by
//! default it reads only the upper triangle: entry a_ij (j > i) serves both y_i += a_ij x_j and
//! y_j += a_ij x_i, half the bytes of reading every row. The matrix must be symmetric (every
//! caller symmetrises D_g first); the lower triangle is then never read.

use faer::{MatMut, MatRef};
use rayon::prelude::*;

use crate::error::{Result, SpectralError};
use crate::symmetric_op::symmetric_lin_op;

/// Which symmetric matrix of the distances is decomposed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// D_g itself (the paper, eq. eigen).
    Raw,
    /// D_g ∘ D_g, the squared distances.
    Squared,
    /// −½ J (D_g ∘ D_g) J with J = I − 11ᵀ/n: classical multidimensional scaling.
    Mds,
}

impl Kernel {
    /// Its name on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Raw => "raw",
            Kernel::Squared => "squared",
            Kernel::Mds => "mds",
        }
    }
}

/// Σ_i f(row[i]) · x[i] in f64 with eight independent partial sums (so the compiler can keep
/// them in vector registers: the product streams the matrix once per Krylov vector).
#[inline(always)]
fn dot(row: &[f32], x: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = row.len() / 8;
    for c in 0..chunks {
        let r = &row[c * 8..c * 8 + 8];
        let v = &x[c * 8..c * 8 + 8];
        for l in 0..8 {
            acc[l] += f(r[l] as f64) * v[l];
        }
    }
    let mut tail = 0.0;
    for i in chunks * 8..row.len() {
        tail += f(row[i] as f64) * x[i];
    }
    acc.iter().sum::<f64>() + tail
}

/// How the product reads the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Traversal {
    /// The upper triangle once, each entry used twice (the default: half the memory traffic).
    Upper,
    /// Every row dotted with the input (the plain product; the benchmark's baseline).
    Rows,
}

/// Row blocks of the upper-triangle product: a fixed count, so that the summation order and
/// hence the result do not depend on the number of threads.
const UPPER_PARTS: usize = 16;

/// Inputs of more columns than this are multiplied row by row: each row then serves all the
/// columns from cache, and per-block accumulators would cost UPPER_PARTS·n·c memory.
const UPPER_MAX_COLUMNS: usize = 4;

/// A square distance matrix (f32, row-major, borrowed) seen through a [`Kernel`].
#[derive(Debug, Clone, Copy)]
pub struct DistanceOperator<'a> {
    data: &'a [f32],
    n: usize,
    kernel: Kernel,
    traversal: Traversal,
}

/// `acc + Σ_l f(row[l])·x[l]`, and `y[l] += f(row[l])·xi` for every l, in one pass over `row`.
#[inline(always)]
fn dot_and_axpy(row: &[f32], x: &[f64], y: &mut [f64], xi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut acc = [0.0f64; 8];
    let chunks = row.len() / 8;
    for c in 0..chunks {
        let r = &row[c * 8..c * 8 + 8];
        let v = &x[c * 8..c * 8 + 8];
        let w = &mut y[c * 8..c * 8 + 8];
        for l in 0..8 {
            let a = f(r[l] as f64);
            acc[l] += a * v[l];
            w[l] += a * xi;
        }
    }
    let mut tail = 0.0;
    for i in chunks * 8..row.len() {
        let a = f(row[i] as f64);
        tail += a * x[i];
        y[i] += a * xi;
    }
    acc.iter().sum::<f64>() + tail
}

/// Row boundaries splitting the upper triangle of an n×n matrix into `parts` blocks of about
/// equal entry counts (row i holds n − i of them).
fn upper_blocks(n: usize, parts: usize) -> Vec<usize> {
    let total = (n * (n + 1) / 2) as f64;
    let mut bounds = vec![0usize];
    let mut done = 0.0f64;
    let mut i = 0usize;
    for t in 1..parts {
        let goal = total * t as f64 / parts as f64;
        while i < n && done < goal {
            done += (n - i) as f64;
            i += 1;
        }
        bounds.push(i);
    }
    bounds.push(n);
    bounds
}

/// The index of the first non-finite entry of `data`: blocks scanned in parallel by a fold
/// without early exit (a parallel per-entry search checks a shared stop flag at every entry),
/// then the first block with one searched entry by entry.
fn first_non_finite(data: &[f32]) -> Option<usize> {
    const BLOCK: usize = 1 << 14;
    let block = data
        .par_chunks(BLOCK)
        .position_first(|b| b.iter().fold(false, |bad, d| bad | !d.is_finite()))?;
    let start = block * BLOCK;
    data[start..]
        .iter()
        .position(|d| !d.is_finite())
        .map(|i| start + i)
}

impl<'a> DistanceOperator<'a> {
    /// Wraps an n×n matrix; refuses a wrong length and non-finite entries (distances across
    /// disconnected components are +inf: decompose each component on its own).
    pub fn new(data: &'a [f32], n: usize, kernel: Kernel) -> Result<Self> {
        if data.len() != n * n {
            return Err(SpectralError::Shape(format!(
                "{} entries is not a square {n}×{n} matrix",
                data.len()
            )));
        }
        if let Some(i) = first_non_finite(data) {
            return Err(SpectralError::Shape(format!(
                "entry ({}, {}) is {}: the mesh is not connected (decompose each component)",
                i / n,
                i % n,
                data[i]
            )));
        }
        Ok(DistanceOperator {
            data,
            n,
            kernel,
            traversal: Traversal::Upper,
        })
    }

    /// The same operator reading the matrix as `traversal` says (same result up to rounding).
    pub fn reading(self, traversal: Traversal) -> Self {
        DistanceOperator { traversal, ..self }
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// `out = K · rhs` for an n×c block, rows in parallel: [`BLOCK`] columns in one pass over the
    /// upper triangle, up to [`UPPER_MAX_COLUMNS`] others a column at a time, more row by row.
    pub(crate) fn apply_block(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>) {
        let n = self.n;
        let c = rhs.ncols();
        // The inputs as contiguous columns; for MDS, centred first (J x).
        let mut cols: Vec<Vec<f64>> = (0..c)
            .map(|j| (0..n).map(|i| rhs[(i, j)]).collect())
            .collect();
        if self.kernel == Kernel::Mds {
            for col in &mut cols {
                let mean = col.iter().sum::<f64>() / n as f64;
                col.iter_mut().for_each(|x| *x -= mean);
            }
        }
        let result = if self.traversal == Traversal::Upper && c == BLOCK {
            // A block (block Lanczos): every entry multiplies all the columns in one pass.
            let x: Vec<[f64; BLOCK]> = (0..n)
                .map(|i| std::array::from_fn(|j| cols[j][i]))
                .collect();
            let y = match self.kernel {
                Kernel::Raw => self.upper_block_product(&x, |d| d),
                Kernel::Squared | Kernel::Mds => self.upper_block_product(&x, |d| d * d),
            };
            y.into_iter().flatten().collect()
        } else if self.traversal == Traversal::Upper && c <= UPPER_MAX_COLUMNS {
            match self.kernel {
                Kernel::Raw => self.upper_product(&cols, |d| d),
                Kernel::Squared | Kernel::Mds => self.upper_product(&cols, |d| d * d),
            }
        } else {
            self.row_product(&cols)
        };
        for j in 0..c {
            let mut col: Vec<f64> = (0..n).map(|i| result[i * c + j]).collect();
            if self.kernel == Kernel::Mds {
                let mean = col.iter().sum::<f64>() / n as f64;
                col.iter_mut().for_each(|x| *x = -0.5 * (*x - mean));
            }
            for (i, v) in col.into_iter().enumerate() {
                out[(i, j)] = v;
            }
        }
    }
}

impl DistanceOperator<'_> {
    /// K·x for the columns `cols`, every row dotted with each (result row-major n × c).
    fn row_product(&self, cols: &[Vec<f64>]) -> Vec<f64> {
        let (n, c) = (self.n, cols.len());
        let mut result = vec![0.0f64; n * c];
        result
            .par_chunks_mut(c.max(1))
            .enumerate()
            .for_each(|(i, acc)| {
                let row = &self.data[i * n..(i + 1) * n];
                for (j, col) in cols.iter().enumerate() {
                    acc[j] = match self.kernel {
                        Kernel::Raw => dot(row, col, |d| d),
                        Kernel::Squared | Kernel::Mds => dot(row, col, |d| d * d),
                    };
                }
            });
        result
    }

    /// K·x for the columns `cols` from the upper triangle only (module doc): blocks of rows in
    /// parallel, each with its own accumulator for the scattered y_j terms, summed in block
    /// order (result row-major n × c).
    fn upper_product(&self, cols: &[Vec<f64>], f: impl Fn(f64) -> f64 + Sync + Copy) -> Vec<f64> {
        let (n, c) = (self.n, cols.len());
        let bounds = upper_blocks(n, UPPER_PARTS.min(n.max(1)));
        let partials: Vec<Vec<f64>> = bounds
            .windows(2)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|w| {
                // Column-major n × c accumulator of this block.
                let mut y = vec![0.0f64; n * c];
                for (j, x) in cols.iter().enumerate() {
                    upper_rows(self.data, n, w[0]..w[1], x, &mut y[j * n..(j + 1) * n], f);
                }
                y
            })
            .collect();
        let mut result = vec![0.0f64; n * c];
        for y in &partials {
            for j in 0..c {
                for i in 0..n {
                    result[i * c + j] += y[j * n + i];
                }
            }
        }
        result
    }

    /// K·x for a block of [`BLOCK`] columns from the upper triangle, all columns in one pass
    /// over each entry (the block Lanczos iteration's product: one read of the matrix serves
    /// four vectors). `x` and the result are row-major n × [`BLOCK`].
    fn upper_block_product(
        &self,
        x: &[[f64; BLOCK]],
        f: impl Fn(f64) -> f64 + Sync + Copy,
    ) -> Vec<[f64; BLOCK]> {
        let n = self.n;
        assert_eq!(
            x.len(),
            n,
            "a block of {} rows for a {n}×{n} matrix",
            x.len()
        );
        let bounds = upper_blocks(n, UPPER_PARTS.min(n.max(1)));
        let partials: Vec<Vec<[f64; BLOCK]>> = bounds
            .windows(2)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(|w| {
                let mut y = vec![[0.0f64; BLOCK]; n];
                upper_rows_block(self.data, n, w[0]..w[1], x, &mut y, f);
                y
            })
            .collect();
        let mut result = vec![[0.0f64; BLOCK]; n];
        for y in &partials {
            for (r, v) in result.iter_mut().zip(y) {
                for c in 0..BLOCK {
                    r[c] += v[c];
                }
            }
        }
        result
    }
}

/// Columns in the block product ([`DistanceOperator::upper_block_product`]).
pub(crate) const BLOCK: usize = 4;

/// y += (upper-triangle rows `rows` of f(D), mirrored) · x for a block of [`BLOCK`] columns
/// (row-major): AVX2 build where the CPU has it, as [`upper_rows`].
fn upper_rows_block(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[[f64; BLOCK]],
    y: &mut [[f64; BLOCK]],
    f: impl Fn(f64) -> f64 + Copy,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { upper_rows_block_avx2(d, n, rows, x, y, f) };
        return;
    }
    upper_rows_block_generic(d, n, rows, x, y, f);
}

/// [`upper_rows_block_generic`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn upper_rows_block_avx2(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[[f64; BLOCK]],
    y: &mut [[f64; BLOCK]],
    f: impl Fn(f64) -> f64 + Copy,
) {
    upper_rows_block_generic(d, n, rows, x, y, f);
}

/// The kernel of [`upper_rows_block`]: rows in groups of [`GROUP`] (their small triangle entry
/// by entry, their common columns beyond it in one pass), each entry multiplying all the
/// block's columns at once.
#[inline(always)]
fn upper_rows_block_generic(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[[f64; BLOCK]],
    y: &mut [[f64; BLOCK]],
    f: impl Fn(f64) -> f64 + Copy,
) {
    let axpy = |acc: &mut [f64; BLOCK], a: f64, v: &[f64; BLOCK]| {
        for c in 0..BLOCK {
            acc[c] += a * v[c];
        }
    };
    let mut i = rows.start;
    while i < rows.end {
        let g = GROUP.min(rows.end - i);
        // The g × g corner (diagonal included).
        for r in i..i + g {
            let a = f(d[r * n + r] as f64);
            let xr = x[r];
            axpy(&mut y[r], a, &xr);
            for j in r + 1..i + g {
                let a = f(d[r * n + j] as f64);
                let (xj, xr) = (x[j], x[r]);
                axpy(&mut y[r], a, &xj);
                axpy(&mut y[j], a, &xr);
            }
        }
        let start = i + g;
        if g == GROUP {
            let group: [&[f32]; GROUP] =
                std::array::from_fn(|r| &d[(i + r) * n + start..(i + r + 1) * n]);
            let xi: [[f64; BLOCK]; GROUP] = std::array::from_fn(|r| x[i + r]);
            let mut acc = [[0.0f64; BLOCK]; GROUP];
            let (xs, ys) = (&x[start..n], &mut y[start..n]);
            // Equal lengths, so that the loop's indexing needs no bounds checks.
            let group: [&[f32]; GROUP] = std::array::from_fn(|r| &group[r][..xs.len()]);
            for (l, (xl, yl)) in xs.iter().zip(ys.iter_mut()).enumerate() {
                let mut yv = *yl;
                for r in 0..GROUP {
                    let a = f(group[r][l] as f64);
                    axpy(&mut acc[r], a, xl);
                    axpy(&mut yv, a, &xi[r]);
                }
                *yl = yv;
            }
            for r in 0..GROUP {
                let sum = acc[r];
                axpy(&mut y[i + r], 1.0, &sum);
            }
        } else {
            for r in i..i + g {
                let row = &d[r * n + start..(r + 1) * n];
                let xr = x[r];
                let mut acc = [0.0f64; BLOCK];
                for (l, &e) in row.iter().enumerate() {
                    let a = f(e as f64);
                    axpy(&mut acc, a, &x[start + l]);
                    axpy(&mut y[start + l], a, &xr);
                }
                axpy(&mut y[r], 1.0, &acc);
            }
        }
        i += g;
    }
}

/// Rows of the upper triangle at a time in the product kernel: each loaded x_j, y_j serves
/// this many matrix entries.
const GROUP: usize = 4;

/// y += (upper-triangle rows `rows` of f(D), mirrored) · x: the y_i terms of those rows and the
/// y_j terms they scatter (j > i). Dispatches to an AVX2 build of the same code where the CPU
/// has it (the default x86-64 target has two f64 lanes, AVX2 four).
fn upper_rows(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[f64],
    y: &mut [f64],
    f: impl Fn(f64) -> f64 + Copy,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked just above).
        unsafe { upper_rows_avx2(d, n, rows, x, y, f) };
        return;
    }
    upper_rows_generic(d, n, rows, x, y, f);
}

/// [`upper_rows_generic`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn upper_rows_avx2(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[f64],
    y: &mut [f64],
    f: impl Fn(f64) -> f64 + Copy,
) {
    upper_rows_generic(d, n, rows, x, y, f);
}

/// The kernel of [`upper_rows`]: rows in groups of [`GROUP`], whose small triangle among
/// themselves is done entry by entry and whose common columns beyond it in one pass.
#[inline(always)]
fn upper_rows_generic(
    d: &[f32],
    n: usize,
    rows: std::ops::Range<usize>,
    x: &[f64],
    y: &mut [f64],
    f: impl Fn(f64) -> f64 + Copy,
) {
    let mut i = rows.start;
    while i + GROUP <= rows.end {
        // The GROUP × GROUP corner (diagonal included).
        for r in i..i + GROUP {
            y[r] += f(d[r * n + r] as f64) * x[r];
            for j in r + 1..i + GROUP {
                let a = f(d[r * n + j] as f64);
                y[r] += a * x[j];
                y[j] += a * x[r];
            }
        }
        let start = i + GROUP;
        let group: [&[f32]; GROUP] =
            std::array::from_fn(|r| &d[(i + r) * n + start..(i + r + 1) * n]);
        let xi: [f64; GROUP] = std::array::from_fn(|r| x[i + r]);
        let sums = dot_and_axpy_group(group, &x[start..], &mut y[start..], xi, f);
        for r in 0..GROUP {
            y[i + r] += sums[r];
        }
        i += GROUP;
    }
    for r in i..rows.end {
        let row = &d[r * n + r..(r + 1) * n];
        let (head, rest) = y.split_at_mut(r + 1);
        let off = dot_and_axpy(&row[1..], &x[r + 1..], rest, x[r], f);
        head[r] += f(row[0] as f64) * x[r] + off;
    }
}

/// For each of the rows: Σ_l f(row[l])·x[l]; and y[l] += Σ_rows f(row[l])·xi[row], in one
/// pass over the columns (four lanes of partial sums per row).
#[inline(always)]
fn dot_and_axpy_group(
    rows: [&[f32]; GROUP],
    x: &[f64],
    y: &mut [f64],
    xi: [f64; GROUP],
    f: impl Fn(f64) -> f64,
) -> [f64; GROUP] {
    const LANES: usize = 4;
    let len = x.len();
    let mut acc = [[0.0f64; LANES]; GROUP];
    let chunks = len / LANES;
    for c in 0..chunks {
        let base = c * LANES;
        let xs = &x[base..base + LANES];
        let ys = &mut y[base..base + LANES];
        let mut yv = [0.0f64; LANES];
        yv.copy_from_slice(ys);
        for r in 0..GROUP {
            let row = &rows[r][base..base + LANES];
            for l in 0..LANES {
                let a = f(row[l] as f64);
                acc[r][l] += a * xs[l];
                yv[l] += a * xi[r];
            }
        }
        ys.copy_from_slice(&yv);
    }
    let mut sums: [f64; GROUP] = std::array::from_fn(|r| acc[r].iter().sum());
    for l in chunks * LANES..len {
        for r in 0..GROUP {
            let a = f(rows[r][l] as f64);
            sums[r] += a * x[l];
            y[l] += a * xi[r];
        }
    }
    sums
}

symmetric_lin_op!(DistanceOperator<'_>, |this| this.n);

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric n×n matrix with a zero diagonal and pseudo-random positive entries.
    fn symmetric(n: usize) -> Vec<f32> {
        let mut state = 7u64;
        let mut d = vec![0.0f32; n * n];
        for i in 0..n {
            for j in i + 1..n {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                let v = ((state >> 40) as f32) / (1u64 << 24) as f32 + 0.1;
                d[i * n + j] = v;
                d[j * n + i] = v;
            }
        }
        d
    }

    #[test]
    fn the_first_non_finite_entry_is_found_in_any_block_and_named() {
        let n = 300;
        let clean = symmetric(n);
        assert_eq!(first_non_finite(&clean), None);
        assert!(DistanceOperator::new(&clean, n, Kernel::Raw).is_ok());
        // Entries in the first block, on a block's edge and in the last block; the first wins.
        for bad in [[5usize, 70_000], [16_383, 16_384], [89_999, 89_998]] {
            for value in [f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
                let mut d = clean.clone();
                d[bad[0]] = value;
                d[bad[1]] = f32::INFINITY;
                let first = bad[0].min(bad[1]);
                assert_eq!(first_non_finite(&d), Some(first), "{bad:?} {value}");
                let e = DistanceOperator::new(&d, n, Kernel::Raw).unwrap_err();
                let named = format!("entry ({}, {})", first / n, first % n);
                assert!(e.to_string().contains(&named), "{e}");
            }
        }
    }

    #[test]
    fn upper_triangle_product_equals_the_row_product() {
        for n in [1usize, 2, 7, 37, 130] {
            let d = symmetric(n);
            for c in [1usize, 3, 4] {
                let cols: Vec<Vec<f64>> = (0..c)
                    .map(|j| {
                        (0..n)
                            .map(|i| ((i * 7 + j * 3) % 11) as f64 - 5.0)
                            .collect()
                    })
                    .collect();
                for kernel in [Kernel::Raw, Kernel::Squared] {
                    let op = DistanceOperator::new(&d, n, kernel).unwrap();
                    let rows = op.row_product(&cols);
                    let upper = match kernel {
                        Kernel::Raw => op.upper_product(&cols, |x| x),
                        _ => op.upper_product(&cols, |x| x * x),
                    };
                    for (a, b) in rows.iter().zip(&upper) {
                        assert!(
                            (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                            "n {n}, c {c}, {kernel:?}: {a} vs {b}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_four_column_product_equals_the_row_product_for_every_kernel() {
        for n in [1usize, 3, 6, 37, 130] {
            let d = symmetric(n);
            let rhs =
                faer::Mat::<f64>::from_fn(n, BLOCK, |i, j| ((i * 5 + j * 7) % 13) as f64 - 6.0);
            for kernel in [Kernel::Raw, Kernel::Squared, Kernel::Mds] {
                let op = DistanceOperator::new(&d, n, kernel).unwrap();
                let mut four = faer::Mat::<f64>::zeros(n, BLOCK);
                op.apply_block(four.as_mut(), rhs.as_ref());
                let mut rows = faer::Mat::<f64>::zeros(n, BLOCK);
                op.reading(Traversal::Rows)
                    .apply_block(rows.as_mut(), rhs.as_ref());
                for i in 0..n {
                    for j in 0..BLOCK {
                        let (a, b) = (rows[(i, j)], four[(i, j)]);
                        assert!(
                            (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                            "n {n}, {kernel:?}, ({i}, {j}): {a} vs {b}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn upper_blocks_cover_every_row_once_with_balanced_work() {
        for n in [1usize, 5, 16, 1000] {
            let b = upper_blocks(n, UPPER_PARTS.min(n));
            assert_eq!(b[0], 0);
            assert_eq!(*b.last().unwrap(), n);
            assert!(b.windows(2).all(|w| w[0] <= w[1]), "{b:?}");
        }
        let n = 1000;
        let b = upper_blocks(n, 16);
        let work = |w: &[usize]| (w[0]..w[1]).map(|i| n - i).sum::<usize>();
        let max = b.windows(2).map(work).max().unwrap();
        assert!(max <= n * (n + 1) / 2 / 16 + n, "unbalanced blocks {b:?}");
    }
}
