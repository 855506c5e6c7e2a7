//! The eigensolver call: the top-k eigenpairs of a distance kernel by largest |eigenvalue|
//! (block Lanczos, `block_lanczos`, or faer's Krylov–Schur `partial_self_adjoint_eigen`), with
//! a deterministic order and sign.
//!
//! Order: |λ| descending ("lower-order" eigenvectors in the paper's sense come first; Φ¹ of the
//! raw D_g is the Perron vector). D_g is indefinite, so large negative eigenvalues are among them.
//! Sign: each eigenvector is flipped so that its third moment Σ φ(p)³ is positive — a choice that
//! depends only on the distribution of values, not on vertex order, so two isometric shapes with
//! different numberings get the same signs where the distribution is skewed; where it is nearly
//! symmetric (|Σφ³| below 1e-9 of Σ|φ|³) the entry of largest magnitude is made positive.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::matrix_free::eigen::{
    PartialEigenParams, partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch,
};
use faer::{Col, Mat, Par};

use crate::block_lanczos::block_lanczos;
use crate::error::{Result, SpectralError};
use crate::operator::{BLOCK, DistanceOperator};

/// Top-k eigenpairs of a symmetric kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Spectrum {
    /// Eigenvalues, |λ| descending.
    pub values: Vec<f64>,
    /// Eigenvectors (unit length), column j for `values[j]`, stored column-major: n × k.
    pub vectors: Vec<f64>,
    /// Matrix order.
    pub n: usize,
}

impl Spectrum {
    /// Number of eigenpairs.
    pub fn k(&self) -> usize {
        self.values.len()
    }

    /// Eigenvector j.
    pub fn vector(&self, j: usize) -> &[f64] {
        &self.vectors[j * self.n..(j + 1) * self.n]
    }
}

/// The spectrum of the eigenpairs `order` names, in that order: the value of pair j is
/// `value(j)`, entry i of its vector `vector(i, j)`, each vector flipped to the module's sign
/// convention.
pub(crate) fn ordered(
    n: usize,
    order: &[usize],
    vector: impl Fn(usize, usize) -> f64,
    value: impl Fn(usize) -> f64,
) -> Spectrum {
    let mut vectors = Vec::with_capacity(n * order.len());
    let mut values = Vec::with_capacity(order.len());
    for &j in order {
        let mut v: Vec<f64> = (0..n).map(|i| vector(i, j)).collect();
        orient(&mut v);
        vectors.extend(v);
        values.push(value(j));
    }
    Spectrum { values, vectors, n }
}

/// Flips `v` to the sign convention of the module.
pub(crate) fn orient(v: &mut [f64]) {
    let m3: f64 = v.iter().map(|x| x * x * x).sum();
    let a3: f64 = v.iter().map(|x| (x * x * x).abs()).sum();
    let flip = if m3.abs() > 1e-9 * a3 {
        m3 < 0.0
    } else {
        let big = v
            .iter()
            .copied()
            .fold(0.0f64, |b, x| if x.abs() > b.abs() { x } else { b });
        big < 0.0
    };
    if flip {
        v.iter_mut().for_each(|x| *x = -*x);
    }
}

/// Which iteration [`top_k_using`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// Block Lanczos, four vectors a pass over the matrix (`block_lanczos`), falling back to
    /// Krylov–Schur where its basis runs out: the default.
    BlockLanczos,
    /// faer's Krylov–Schur, one vector a pass (the benchmark's baseline).
    KrylovSchur,
}

/// The `k` eigenpairs of largest |λ| of `op`, to tolerance `tol` (1e-10 is plenty): residuals
/// at most `tol` · |λ_1| (block Lanczos) or `tol` (Krylov–Schur's estimate).
pub fn top_k(op: &DistanceOperator<'_>, k: usize, tol: f64) -> Result<Spectrum> {
    top_k_using(op, k, tol, Solver::BlockLanczos)
}

/// [`top_k`] with the iteration chosen.
pub fn top_k_using(
    op: &DistanceOperator<'_>,
    k: usize,
    tol: f64,
    solver: Solver,
) -> Result<Spectrum> {
    let n = op.dim();
    if k == 0 || k > n {
        return Err(SpectralError::Request(format!(
            "asked for {k} eigenpairs of a {n}×{n} matrix (1..={n})"
        )));
    }
    // A basis of up to six times the pairs and a block more (96 at least: BCICP's 5k TOSCA and
    // FAUST matrices converge at 80–92 for k = 20); small matrices go to Krylov–Schur, whose
    // basis may span most of the space.
    let max_dim = (6 * (k + BLOCK)).max(96);
    if solver == Solver::BlockLanczos && n >= 2 * max_dim {
        let apply =
            |out: faer::MatMut<'_, f64>, rhs: faer::MatRef<'_, f64>| op.apply_block(out, rhs);
        if let Some((vals, vecs)) = block_lanczos(n, apply, k, tol, (max_dim, BLOCK)) {
            let order: Vec<usize> = (0..k).collect();
            return Ok(ordered(n, &order, |i, j| vecs[(i, j)], |j| vals[j]));
        }
    }
    // A few more pairs than needed: the last requested ones then converge reliably.
    let want = (k + 4).min(n);
    // A basis of twice that (at least 32), and faer's default 1000 restarts.
    let (vals, vecs, converged) = krylov_largest(op, want, tol, ((2 * want).max(32), 1000));
    if converged < k {
        return Err(SpectralError::NotConverged {
            converged,
            wanted: k,
        });
    }
    let mut order: Vec<usize> = (0..converged.min(want)).collect();
    order.sort_by(|&a, &b| vals[b].abs().total_cmp(&vals[a].abs()).then(a.cmp(&b)));
    order.truncate(k);
    tracing::debug!(n, k, converged, "eigenpairs");
    Ok(ordered(n, &order, |i, j| vecs[(i, j)], |j| vals[j]))
}

/// The iterations' deterministic pseudo-random start entries in [−½, ½) (a linear congruential
/// sequence: the same start on every machine).
pub(crate) fn start_values() -> impl FnMut() -> f64 {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// The `want` eigenpairs of largest eigenvalue (in magnitude) of the symmetric operator `op`
/// by faer's Krylov–Schur iteration from a deterministic start vector: the values, the vectors
/// (n × want) and how many converged to `tol`.
pub(crate) fn krylov_largest(
    op: &impl faer::matrix_free::LinOp<f64>,
    want: usize,
    tol: f64,
    (max_dim, max_restarts): (usize, usize),
) -> (Vec<f64>, Mat<f64>, usize) {
    let n = op.nrows();
    let par = if rayon::current_num_threads() > 1 {
        Par::rayon(0)
    } else {
        Par::Seq
    };
    let params = PartialEigenParams {
        max_dim: max_dim.max(want + 1).min(n),
        max_restarts,
        ..Default::default()
    };
    let mut vecs = Mat::<f64>::zeros(n, want);
    let mut vals = vec![0.0f64; want];
    // A deterministic start vector with components in every direction (the all-ones vector is
    // in the null space of the MDS kernel).
    let mut next = start_values();
    let v0 = Col::<f64>::from_fn(n, |_| next());
    let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch::<f64>(
        op, want, par, params,
    ));
    let info = partial_self_adjoint_eigen(
        vecs.as_mut(),
        &mut vals,
        op,
        v0.as_ref(),
        tol,
        par,
        MemStack::new(&mut mem),
        params,
    );
    (vals, vecs, info.n_converged_eigen)
}
