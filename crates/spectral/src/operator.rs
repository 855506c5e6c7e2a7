//! The distance matrix as a linear operator for faer's Krylov eigensolver: it reads the f32
//! matrix in place (no second n² copy, no f64 copy) and applies one of the kernels of D_g.

use faer::dyn_stack::{MemStack, StackReq};
use faer::{MatMut, MatRef, Par};
use rayon::prelude::*;

use crate::error::{Result, SpectralError};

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

/// A square distance matrix (f32, row-major, borrowed) seen through a [`Kernel`].
#[derive(Debug, Clone, Copy)]
pub struct DistanceOperator<'a> {
    data: &'a [f32],
    n: usize,
    kernel: Kernel,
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
        if let Some(i) = data.par_iter().position_any(|d| !d.is_finite()) {
            return Err(SpectralError::Shape(format!(
                "entry ({}, {}) is {}: the mesh is not connected (decompose each component)",
                i / n,
                i % n,
                data[i]
            )));
        }
        Ok(DistanceOperator { data, n, kernel })
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// `out = K · rhs` for an n×c block, columns at a time, rows in parallel.
    fn apply_block(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>) {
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

impl faer::matrix_free::LinOp<f64> for DistanceOperator<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }

    fn nrows(&self) -> usize {
        self.n
    }

    fn ncols(&self) -> usize {
        self.n
    }

    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        self.apply_block(out, rhs);
    }

    fn conj_apply(
        &self,
        out: MatMut<'_, f64>,
        rhs: MatRef<'_, f64>,
        _par: Par,
        _stack: &mut MemStack,
    ) {
        // Real symmetric: the conjugate is the operator itself.
        self.apply_block(out, rhs);
    }
}
