//! The least-squares fit both functional-map steps share: C minimising Σ_r w_r |A_r C − B_r|²
//! by the normal equations and a Cholesky factorisation.

use faer::Mat;
use faer::linalg::solvers::Solve;

/// C (k × m) minimising Σ_r w_r |A_r C − B_r|² over the rows r of `a` (rows × k) and `b`
/// (rows × m), with every weight 1 where `weights` is None; a Gram matrix that is not positive
/// definite (too few rows) gives Aᵀ W B itself.
pub(crate) fn least_squares(a: &Mat<f64>, b: &Mat<f64>, weights: Option<&[f64]>) -> Mat<f64> {
    assert_eq!(a.nrows(), b.nrows(), "one target row per fitted row");
    let weighted;
    let wa = match weights {
        Some(w) => {
            assert_eq!(w.len(), a.nrows(), "one weight per row");
            weighted = Mat::<f64>::from_fn(a.nrows(), a.ncols(), |r, j| w[r] * a[(r, j)]);
            &weighted
        }
        None => a,
    };
    let gram = wa.transpose() * a;
    let rhs = wa.transpose() * b;
    match gram.llt(faer::Side::Lower) {
        Ok(llt) => llt.solve(&rhs),
        Err(_) => rhs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_linear_relation_is_recovered_and_weights_pick_the_rows_that_count() {
        // B = A C exactly on every row but the last, which is off; with that row weighted
        // (almost) away the fit is C, unweighted it is pulled off.
        let c = Mat::<f64>::from_fn(2, 2, |i, j| [[1.0, 2.0], [-0.5, 3.0]][i][j]);
        let a = Mat::<f64>::from_fn(5, 2, |r, j| ((r * 3 + j * 7) % 5) as f64 + 0.5 * j as f64);
        let mut b = &a * &c;
        b[(4, 0)] += 10.0;
        let w = [1.0, 1.0, 1.0, 1.0, 1e-12];
        let fitted = least_squares(&a, &b, Some(&w));
        let plain = least_squares(&a, &b, None);
        for i in 0..2 {
            for j in 0..2 {
                assert!((fitted[(i, j)] - c[(i, j)]).abs() < 1e-6, "{fitted:?}");
            }
        }
        let off = (0..4)
            .map(|ij| (plain[(ij / 2, ij % 2)] - c[(ij / 2, ij % 2)]).abs())
            .fold(0.0, f64::max);
        assert!(
            off > 0.1,
            "the unweighted fit ignored the outlier: {plain:?}"
        );
    }
}
