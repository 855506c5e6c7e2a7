//! Landmark (Nyström) eigenpairs for meshes whose n² matrix does not fit: from m landmark rows
//! C = A[L, :] of the kernel (m × n, what the engine computes for m sources), the top-k
//! eigenpairs of the low-rank approximation A ≈ Cᵀ W⁺ C with W = A[L, L]:
//!
//!   C = (QR)ᵀ (thin QR of the n × m matrix Cᵀ), M = R W⁺ Rᵀ (m × m) = V Σ Vᵀ,
//!   eigenvalues Σ, eigenvectors Q V — orthonormal, O(n·m²) time and O(n·m) memory.
//!
//! W is indefinite like D_g, and inverting its small eigenvalues creates spurious large ones in
//! the result, so W⁺ drops those below [`CUTOFF`] of the largest in magnitude (measured on a 5k
//! creature with m = 500: cut-offs 1e-10 and 1e-8 give a spurious fourth eigenvalue, 1e-6 to 1e-3
//! give the top ten within 0.3 %; 1e-4 has the best subspace, cosines ≥ 0.99999).
//! [`subspace_cosines`] measures the result against the exact top-k where both fit.

use faer::{Mat, Side};

use crate::eigen::{Spectrum, ordered};
use crate::error::{Result, SpectralError};
use crate::operator::Kernel;

/// Relative cut-off of the landmark matrix's eigenvalues in W⁺.
pub const CUTOFF: f64 = 1e-4;

/// The top-k Nyström eigenpairs of `kernel` from landmark `rows` (`landmarks.len() × n`,
/// row-major f32 distances: row a holds the distances from vertex `landmarks[a]`).
pub fn nystrom(
    rows: &[f32],
    landmarks: &[u32],
    n: usize,
    kernel: Kernel,
    k: usize,
) -> Result<Spectrum> {
    let m = landmarks.len();
    if rows.len() != m * n {
        return Err(SpectralError::Shape(format!(
            "{} entries for {m} landmark rows of {n}",
            rows.len()
        )));
    }
    if kernel == Kernel::Mds {
        return Err(SpectralError::Request(
            "the Nyström extension is implemented for the raw and squared kernels".into(),
        ));
    }
    if k == 0 || k > m {
        return Err(SpectralError::Request(format!(
            "asked for {k} eigenpairs from {m} landmarks (1..={m})"
        )));
    }
    if let Some(&bad) = landmarks.iter().find(|&&l| l as usize >= n) {
        return Err(SpectralError::Request(format!(
            "landmark {bad} is not a vertex (n = {n})"
        )));
    }
    if let Some(i) = rows.iter().position(|d| !d.is_finite()) {
        return Err(SpectralError::Shape(format!(
            "landmark row {} reaches vertex {} at {}: the mesh is not connected",
            i / n,
            i % n,
            rows[i]
        )));
    }
    let f = |d: f32| {
        let d = d as f64;
        if kernel == Kernel::Squared { d * d } else { d }
    };
    // Cᵀ as an n × m matrix.
    let ct = Mat::<f64>::from_fn(n, m, |i, a| f(rows[a * n + i]));
    let w = Mat::<f64>::from_fn(m, m, |a, b| {
        0.5 * (f(rows[a * n + landmarks[b] as usize]) + f(rows[b * n + landmarks[a] as usize]))
    });
    let evd = w
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| SpectralError::Request(format!("landmark matrix: {e:?}")))?;
    let (u, s) = (evd.U(), evd.S());
    let wmax = (0..m).map(|i| s[i].abs()).fold(0.0f64, f64::max);
    let winv = Mat::<f64>::from_fn(m, m, |a, b| {
        (0..m)
            .filter(|&i| s[i].abs() > CUTOFF * wmax)
            .map(|i| u[(a, i)] * u[(b, i)] / s[i])
            .sum()
    });
    let qr = ct.qr();
    let q = qr.compute_thin_Q();
    let r = qr.thin_R().to_owned();
    let mm = &r * &winv * r.transpose();
    let mm = Mat::<f64>::from_fn(m, m, |a, b| 0.5 * (mm[(a, b)] + mm[(b, a)]));
    let evd = mm
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| SpectralError::Request(format!("projected matrix: {e:?}")))?;
    let (v, sig) = (evd.U(), evd.S());
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| sig[b].abs().total_cmp(&sig[a].abs()).then(a.cmp(&b)));
    order.truncate(k);
    let qv = &q * v;
    Ok(ordered(n, &order, |i, j| qv[(i, j)], |j| sig[j]))
}

/// Cosines of the principal angles between the spans of the first `k` eigenvectors of `a` and
/// `b` (1 = same subspace), largest first.
pub fn subspace_cosines(a: &Spectrum, b: &Spectrum, k: usize) -> Vec<f64> {
    let k = k.min(a.k()).min(b.k());
    let g = Mat::<f64>::from_fn(k, k, |i, j| {
        a.vector(i)
            .iter()
            .zip(b.vector(j))
            .map(|(x, y)| x * y)
            .sum()
    });
    let gtg = g.transpose() * &g;
    let mut c: Vec<f64> = gtg
        .self_adjoint_eigenvalues(Side::Lower)
        .map(|v| v.into_iter().map(|x| x.max(0.0).sqrt().min(1.0)).collect())
        .unwrap_or_default();
    c.sort_by(|x, y| y.total_cmp(x));
    c
}
