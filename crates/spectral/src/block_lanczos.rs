//! Block Lanczos for the eigenpairs of largest |λ| of a symmetric operator: D_g's (`crate::eigen`)
//! and the shift-inverted Laplace–Beltrami operator's (`crate::laplace_beltrami`). The Krylov
//! basis grows a block of vectors at a time (four, `crate::operator::BLOCK`), so that each pass
//! over the matrix — bound by memory traffic — and each pass over the basis serves a block
//! instead of one vector (faer's Krylov–Schur takes one vector a pass).
//!
//! With Q_m the orthonormal basis so far (every new block orthogonalised against all of it,
//! twice: block classical Gram–Schmidt with reorthogonalisation, then its columns among
//! themselves), A Q_m = Q_m T_m + R E_mᵀ, where T_m = Q_mᵀ A Q_m and R (n × block) is the next
//! block before normalisation, R = Q_{m+1} B. A Ritz pair (θ, Q_m y) of T_m then has the residual
//! ‖A Q_m y − θ Q_m y‖ = ‖B y_last‖ (y_last: the last block's entries of y), read off without
//! touching the matrix. The iteration stops when the `k` Ritz pairs of largest |θ| have residuals
//! at most `tol` · |θ_1|, or gives up at the basis size it is allowed (the caller then falls back
//! to faer's restarted solver).

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::eigen::start_values;

/// The `k` eigenpairs of largest |λ| of the symmetric operator `apply` (n × n, applied to n ×
/// `block` blocks) with residuals at most `tol` · |λ_1|, found in a basis of at most `max_dim`
/// vectors: the values (|λ| descending) and the vectors (n × k), or None where the basis ran out
/// first.
pub(crate) fn block_lanczos(
    n: usize,
    apply: impl Fn(MatMut<'_, f64>, MatRef<'_, f64>),
    k: usize,
    tol: f64,
    (max_dim, block): (usize, usize),
) -> Option<(Vec<f64>, Mat<f64>)> {
    let block = block.max(1);
    let max_dim = max_dim.min(n) / block * block;
    if k == 0 || max_dim < k + block {
        return None;
    }
    let mut q = Mat::<f64>::zeros(n, max_dim);
    // T_m = Q_mᵀ A Q_m, filled a block of columns at a time.
    let mut t = Mat::<f64>::zeros(max_dim, max_dim);
    let mut random = start_values();
    // The start block: deterministic pseudo-random columns, orthonormalised.
    let mut w = Mat::<f64>::from_fn(n, block, |_, _| random());
    orthonormalise(q.as_ref().subcols(0, 0), w.as_mut(), &mut random);
    q.subcols_mut(0, block).copy_from(&w);
    let mut m = 0;
    let mut looked = 0;
    while m + block <= max_dim {
        apply(w.as_mut(), q.as_ref().subcols(m, block));
        let basis = q.as_ref().subcols(0, m + block);
        // R = A Q_j − Q_m (Q_mᵀ A Q_j), twice; the two coefficient blocks sum to Q_mᵀ A Q_j.
        let mut h = Mat::<f64>::zeros(m + block, block);
        for _ in 0..2 {
            let c = product(basis.transpose(), w.as_ref());
            subtract_product(w.as_mut(), basis, c.as_ref());
            h += &c;
        }
        t.as_mut()
            .submatrix_mut(0, m, m + block, block)
            .copy_from(&h);
        m += block;
        // The next block and its coefficients B (R = Q_next B).
        let b = orthonormalise(basis, w.as_mut(), &mut random);
        // The Ritz pairs of T_m, symmetrised (its upper part holds Q_mᵀ A Q_m exactly): looked
        // at whenever the basis has grown by an eighth since the last look (or is full), so that
        // the m × m decompositions cost little beside the products however large m gets.
        let look = m >= k + block && (8 * m >= 9 * looked || m + block > max_dim);
        if look {
            looked = m;
            let tm = Mat::<f64>::from_fn(m, m, |i, j| {
                let (a, b) = if i <= j { (i, j) } else { (j, i) };
                t[(a, b)]
            });
            let (u, s) = eigen(tm.as_ref())?;
            let mut order: Vec<usize> = (0..m).collect();
            order.sort_by(|&a, &b| s[b].abs().total_cmp(&s[a].abs()).then(a.cmp(&b)));
            order.truncate(k);
            let scale = s[order[0]].abs();
            let converged = order.iter().all(|&j| {
                // ‖B y_last‖ with y_last the last block entries of the Ritz vector.
                let r2: f64 = (0..block)
                    .map(|i| {
                        (0..block)
                            .map(|l| b[(i, l)] * u[(m - block + l, j)])
                            .sum::<f64>()
                            .powi(2)
                    })
                    .sum();
                r2.sqrt() <= tol * scale
            });
            if converged {
                let y = Mat::<f64>::from_fn(m, k, |i, c| u[(i, order[c])]);
                let vectors = product(q.as_ref().subcols(0, m), y.as_ref());
                let values = order.iter().map(|&j| s[j]).collect();
                tracing::debug!(n, k, basis = m, "block Lanczos converged");
                return Some((values, vectors));
            }
        }
        if m + block > max_dim {
            break;
        }
        q.subcols_mut(m, block).copy_from(&w);
    }
    tracing::debug!(n, k, max_dim, "block Lanczos ran out of basis");
    None
}

/// Share of its length a column keeps, against the block's columns before it, below which it is
/// orthogonalised against the basis again (the rounding left along the basis, relative to the
/// column, grows as the column shrinks: the criterion of Daniel, Gragg, Kaufman and Stewart).
const KEPT: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Orthonormalises the columns of `w` (already orthogonal to `basis`'s) among themselves, in
/// place; returns B with w_before = w_after · B (upper triangular). A column that loses most of
/// its length to those before it ([`KEPT`]) is orthogonalised against `basis` again; one that is
/// (nearly) dependent on them is replaced by a random one orthogonal to everything, its B column
/// kept: the block then restarts the invariant subspace's complement. (The passes against the
/// basis are what costs: a column kept needs none.)
fn orthonormalise(
    basis: MatRef<'_, f64>,
    mut w: MatMut<'_, f64>,
    random: &mut impl FnMut() -> f64,
) -> Mat<f64> {
    let (n, cols) = (w.nrows(), w.ncols());
    let mut b = Mat::<f64>::zeros(cols, cols);
    let scale = (0..cols)
        .map(|c| w.as_ref().col(c).norm_l2())
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let none = basis.subcols(0, 0);
    for c in 0..cols {
        let length = w.as_ref().col(c).norm_l2();
        // Two passes against the block's columns before it; the first pass's coefficients are
        // B's.
        for pass in 0..2 {
            let dots = orthogonalise_column(none, w.as_mut(), c);
            if pass == 0 {
                for (l, dot) in dots.into_iter().enumerate() {
                    b[(l, c)] = dot;
                }
            }
        }
        let mut norm = w.as_ref().col(c).norm_l2();
        if norm < KEPT * length {
            for _ in 0..2 {
                orthogonalise_column(basis, w.as_mut(), c);
            }
            norm = w.as_ref().col(c).norm_l2();
        }
        if norm > 1e-10 * scale {
            b[(c, c)] = norm;
        } else {
            // Dependent: a random direction orthogonal to the basis and the block so far.
            for i in 0..n {
                w[(i, c)] = random();
            }
            for _ in 0..2 {
                orthogonalise_column(basis, w.as_mut(), c);
            }
            norm = w.as_ref().col(c).norm_l2();
        }
        let mut col = w.as_mut().col_mut(c);
        col *= 1.0 / norm;
    }
    b
}

/// Makes column `c` of `w` orthogonal to its columns before it (orthonormal already) and to
/// `basis`'s, once; returns its coefficients on the columns before it.
fn orthogonalise_column(basis: MatRef<'_, f64>, mut w: MatMut<'_, f64>, c: usize) -> Vec<f64> {
    let (before, mut after) = w.as_mut().split_at_col_mut(c);
    let mut col = after.as_mut().col_mut(0);
    let dots: Vec<f64> = (0..c)
        .map(|l| before.as_ref().col(l).transpose() * col.as_ref())
        .collect();
    for (l, &dot) in dots.iter().enumerate() {
        col -= dot * before.as_ref().col(l);
    }
    if basis.ncols() > 0 {
        let coef = product(basis.transpose(), col.as_ref().as_mat());
        subtract_product(col.as_mat_mut(), basis, coef.as_ref());
    }
    dots
}

// The dense algebra runs on one thread: faer's parallel products split their sums by the
// threads available, and the spectrum must not depend on the machine's thread count (a cluster
// task and the CLI give the same maps bit for bit).

/// a · b, sequentially.
fn product(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}

/// out −= a · b, sequentially.
fn subtract_product(out: MatMut<'_, f64>, a: MatRef<'_, f64>, b: MatRef<'_, f64>) {
    matmul(out, Accum::Add, a, b, -1.0, Par::Seq);
}

/// The eigenvectors (columns) and eigenvalues of the symmetric `a` (its lower triangle read),
/// sequentially; None where the decomposition fails.
fn eigen(a: MatRef<'_, f64>) -> Option<(Mat<f64>, Vec<f64>)> {
    let n = a.nrows();
    let mut u = Mat::<f64>::zeros(n, n);
    let mut s = Diag::<f64>::zeros(n);
    let scratch =
        self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, Par::Seq, Default::default());
    self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(scratch)),
        Default::default(),
    )
    .ok()?;
    let values = (0..n).map(|i| s[i]).collect();
    Some((u, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric matrix with eigenvalues `values` in a pseudo-random orthonormal basis.
    fn with_spectrum(values: &[f64]) -> Mat<f64> {
        let n = values.len();
        let mut state = 3u64;
        let g = Mat::<f64>::from_fn(n, n, |_, _| {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        });
        let qr = g.qr();
        let q = qr.compute_thin_Q();
        let d = Mat::<f64>::from_fn(n, n, |i, j| if i == j { values[i] } else { 0.0 });
        &q * &d * q.transpose()
    }

    #[test]
    fn finds_the_eigenpairs_of_largest_magnitude_of_an_indefinite_matrix() {
        // λ_j ~ ±1/j², signs mixed as D_g's are; a near-double pair among the wanted ones.
        let n = 300;
        let values: Vec<f64> = (1..=n)
            .map(|j| {
                let v = 1000.0 / (j * j) as f64;
                if j % 3 == 0 { v } else { -v }
            })
            .map(|v| {
                if (v + 1000.0 / 49.0).abs() < 1e-12 {
                    v * 0.999
                } else {
                    v
                }
            })
            .collect();
        let a = with_spectrum(&values);
        let apply = |mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>| out.copy_from(&a * rhs);
        let k = 12;
        let (vals, vecs) = block_lanczos(n, apply, k, 1e-10, (200, 4)).expect("converged");
        let mut want = values.clone();
        want.sort_by(|x, y| y.abs().total_cmp(&x.abs()));
        for j in 0..k {
            assert!(
                (vals[j] - want[j]).abs() <= 1e-9 * want[0].abs(),
                "λ_{j} {} vs {}",
                vals[j],
                want[j]
            );
            let v = vecs.col(j);
            let r = (&a * v - vals[j] * v).norm_l2();
            assert!(r <= 1e-8 * want[0].abs(), "residual {r} of pair {j}");
            assert!((v.norm_l2() - 1.0).abs() < 1e-10);
        }
        let gram = vecs.transpose() * &vecs;
        for i in 0..k {
            for j in 0..k {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (gram[(i, j)] - e).abs() < 1e-9,
                    "not orthonormal at {i},{j}"
                );
            }
        }
    }

    #[test]
    fn a_block_of_nearly_parallel_columns_comes_out_orthonormal_and_orthogonal_to_the_basis() {
        // The block's second column is the first plus a part 10⁻⁷ as long: it keeps under
        // KEPT of its length against the first and is orthogonalised against the basis again.
        let (n, m) = (400, 24);
        let mut random = start_values();
        let mut basis = Mat::<f64>::from_fn(n, m, |_, _| random());
        let empty = Mat::<f64>::zeros(n, 0);
        orthonormalise(empty.as_ref(), basis.as_mut(), &mut random);
        let mut w = Mat::<f64>::from_fn(n, 4, |_, _| random());
        for i in 0..n {
            w[(i, 1)] = w[(i, 0)] + 1e-7 * random();
        }
        // Orthogonal to the basis, as the iteration hands it over.
        for _ in 0..2 {
            let c = product(basis.transpose(), w.as_ref());
            subtract_product(w.as_mut(), basis.as_ref(), c.as_ref());
        }
        let before = w.clone();
        let b = orthonormalise(basis.as_ref(), w.as_mut(), &mut random);
        let gram = w.transpose() * &w;
        for i in 0..4 {
            for j in 0..4 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((gram[(i, j)] - e).abs() < 1e-12, "block Gram {i},{j}");
            }
        }
        let across = basis.transpose() * &w;
        let worst = (0..m)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| across[(i, j)].abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "block against basis {worst}");
        // w_before = w_after · B.
        let back = &w * &b;
        let err = (0..n)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .map(|(i, j)| (back[(i, j)] - before[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "w = w_after · B off by {err}");
    }

    #[test]
    fn a_matrix_of_low_rank_breaks_down_cleanly_and_a_small_basis_gives_up() {
        // Rank 3: the Krylov space is invariant after one block; the random restart keeps the
        // basis orthonormal and the three nonzero pairs come out.
        let n = 60;
        let values: Vec<f64> = (0..n)
            .map(|j| match j {
                0 => 50.0,
                1 => -20.0,
                2 => 5.0,
                _ => 0.0,
            })
            .collect();
        let a = with_spectrum(&values);
        let apply = |mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>| out.copy_from(&a * rhs);
        let (vals, _) = block_lanczos(n, apply, 3, 1e-10, (40, 4)).expect("converged");
        for (v, w) in vals.iter().zip([50.0, -20.0, 5.0]) {
            assert!((v - w).abs() < 1e-8, "{v} vs {w}");
        }
        // A slowly decaying spectrum with room for two blocks only: no answer, not a wrong one.
        let slow: Vec<f64> = (0..n).map(|j| 1.0 + 1e-3 * j as f64).collect();
        let b = with_spectrum(&slow);
        let apply = |mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>| out.copy_from(&b * rhs);
        assert!(block_lanczos(n, apply, 4, 1e-10, (8, 4)).is_none());
    }
}
