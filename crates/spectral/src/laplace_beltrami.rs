//! The Laplace–Beltrami spectrum of a triangle mesh: the `k` smallest eigenpairs of the
//! cotangent Laplacian, W φ = λ M φ, with W the stiffness matrix (w_ij = ½(cot α_ij + cot β_ij),
//! positive semi-definite) and M the lumped mass (a third of each triangle's area to each of
//! its corners). The eigenvectors are M-orthonormal (Σ_p M_p φ_i(p) φ_j(p) = δ_ij).
//!
//! Solved by shift and invert: the largest eigenvalues μ = 1 / (λ + σ) of the symmetric
//! operator M^½ (W + σM)⁻¹ M^½, applied through one sparse Cholesky factorisation of W + σM
//! (positive definite for σ > 0), with block Lanczos (`crate::block_lanczos`; faer's Krylov–Schur
//! iteration where its basis runs out). σ = [`SHIFT`] / area, of
//! the order of the first non-zero eigenvalues (a unit sphere's 2 is 25 / area; BCICP's TOSCA
//! and FAUST shapes 9–11 / area): with σ a hundred times smaller the constant's μ = 1/σ dwarfs
//! the rest and the iteration stalls before the last pairs converge (a 302-vertex creature, 40
//! pairs: over a minute, against 10 ms).

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use faer::{MatMut, MatRef, Side};
use isoscope_mesh::{TriMesh, VertexAreaKind};

use crate::block_lanczos::block_lanczos;
use crate::eigen::{Solver, Spectrum, krylov_largest, ordered};
use crate::error::{Result, SpectralError};
use crate::operator::BLOCK;
use crate::symmetric_op::symmetric_lin_op;

/// σ × area, the shift of the shift-and-invert iteration (module doc).
pub const SHIFT: f64 = 100.0;

/// The block Lanczos basis allowed, in multiples of the pairs sought (with four more).
const BLOCK_BASIS: usize = 4;

/// Krylov–Schur restarts before the solver gives up (an error, not a stall).
const RESTARTS: usize = 300;

/// The lowest eigenpairs of a mesh's Laplace–Beltrami operator.
#[derive(Debug, Clone, PartialEq)]
pub struct LaplaceBeltrami {
    /// Eigenvalues λ ascending (the first ≈ 0: the constants) and their M-orthonormal
    /// eigenvectors.
    pub basis: Spectrum,
    /// The lumped mass of every vertex (its share of the area).
    pub mass: Vec<f64>,
}

impl LaplaceBeltrami {
    /// A basis computed before (e.g. read back from a cache file) with `mesh`'s lumped mass;
    /// an error where its vertex count is not the mesh's.
    pub fn from_basis(mesh: &TriMesh, basis: Spectrum) -> Result<LaplaceBeltrami> {
        let n = mesh.vertex_count();
        if basis.n != n || basis.vectors.len() != n * basis.k() {
            return Err(SpectralError::Request(format!(
                "a Laplace–Beltrami basis of {} entries per vector for a mesh of {n} vertices",
                basis.n
            )));
        }
        let mass = lumped_mass(mesh);
        Ok(LaplaceBeltrami { basis, mass })
    }

    /// Vertex count.
    pub fn n(&self) -> usize {
        self.basis.n
    }

    /// Number of eigenpairs.
    pub fn k(&self) -> usize {
        self.basis.k()
    }

    /// Eigenvalues λ ascending.
    pub fn values(&self) -> &[f64] {
        &self.basis.values
    }

    /// Eigenvector j.
    pub fn vector(&self, j: usize) -> &[f64] {
        self.basis.vector(j)
    }
}

/// Each vertex's lumped (barycentric) mass; a vertex on no triangle gets a tiny one so that
/// W + σM stays definite (it decouples).
fn lumped_mass(mesh: &TriMesh) -> Vec<f64> {
    let floor = 1e-12 * mesh.total_area() / mesh.vertex_count().max(1) as f64;
    mesh.vertex_areas(VertexAreaKind::Barycentric)
        .into_iter()
        .map(|m| m.max(floor))
        .collect()
}

/// The `k` smallest eigenpairs of `mesh`'s cotangent Laplacian (module doc), to relative
/// tolerance `tol` (1e-10 is plenty).
pub fn laplace_beltrami(mesh: &TriMesh, k: usize, tol: f64) -> Result<LaplaceBeltrami> {
    laplace_beltrami_using(mesh, k, tol, Solver::BlockLanczos)
}

/// [`laplace_beltrami`] with the iteration chosen (block Lanczos falls back to Krylov–Schur
/// where its basis runs out).
pub fn laplace_beltrami_using(
    mesh: &TriMesh,
    k: usize,
    tol: f64,
    solver: Solver,
) -> Result<LaplaceBeltrami> {
    let n = mesh.vertex_count();
    if k == 0 || k > n {
        return Err(SpectralError::Request(format!(
            "asked for {k} Laplace–Beltrami eigenpairs of a mesh with {n} vertices (1..={n})"
        )));
    }
    let area = mesh.total_area();
    if !(area.is_finite() && area > 0.0) {
        return Err(SpectralError::Shape(format!(
            "the mesh's area is {area}: no Laplace–Beltrami operator"
        )));
    }
    let mass = lumped_mass(mesh);
    let sigma = SHIFT / area;
    // Where the Krylov basis would span most of the space, the dense decomposition is cheaper
    // (and faer's iteration needs a basis larger than the pairs wanted, below n).
    if 3 * (k + 4) >= n {
        return dense(mesh, &mass, k);
    }
    let op = ShiftInvert::new(mesh, &mass, sigma)?;
    // Four pairs more than asked for, and for Krylov–Schur a basis of three times that: with
    // twice (as for D_g) one of BCICP's TOSCA cats (cat5, 100 pairs) stalled past 1000 restarts;
    // with three times every TOSCA and FAUST shape converges in 0.2–0.5 s. A stall ends after
    // RESTARTS.
    let want = (k + 4).min(n);
    // Block Lanczos first (four vectors a solve and a pass over the basis: BCICP's 78 TOSCA and
    // FAUST shapes converge at 340–384 vectors for k = 120, in half of Krylov–Schur's time, the
    // eigenvalues within 2·10⁻¹³ relative of its); Krylov–Schur where its basis runs out. Either
    // way: μ (descending, λ ascending), ψ, and the order of the k kept.
    let block = (solver == Solver::BlockLanczos && BLOCK_BASIS * want < n)
        .then(|| {
            let apply = |out: MatMut<'_, f64>, rhs: MatRef<'_, f64>| op.apply_block(out, rhs);
            block_lanczos(n, apply, k, tol, (BLOCK_BASIS * want, BLOCK))
        })
        .flatten();
    let (vals, vecs, order) = match block {
        Some((vals, vecs)) => {
            tracing::debug!(n, k, "Laplace–Beltrami eigenpairs (block Lanczos)");
            (vals, vecs, (0..k).collect())
        }
        None => {
            let (vals, vecs, converged) = krylov_largest(&op, want, tol, (3 * want, RESTARTS));
            if converged < k {
                return Err(SpectralError::NotConverged {
                    converged,
                    wanted: k,
                });
            }
            let mut order: Vec<usize> = (0..converged.min(want)).collect();
            order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]).then(a.cmp(&b)));
            order.truncate(k);
            tracing::debug!(n, k, converged, "Laplace–Beltrami eigenpairs");
            (vals, vecs, order)
        }
    };
    // φ = M^-½ ψ, M-orthonormal where ψ is orthonormal; λ = 1/μ − σ.
    let basis = ordered(
        n,
        &order,
        |i, j| vecs[(i, j)] / op.root[i],
        |j| 1.0 / vals[j] - sigma,
    );
    Ok(LaplaceBeltrami { basis, mass })
}

/// [`laplace_beltrami`] of a small mesh by the dense decomposition of M^-½ W M^-½.
fn dense(mesh: &TriMesh, mass: &[f64], k: usize) -> Result<LaplaceBeltrami> {
    let n = mass.len();
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for t in shifted_stiffness(mesh, mass, 0.0) {
        let v = t.val / (mass[t.row] * mass[t.col]).sqrt();
        a[(t.row, t.col)] += v;
        if t.row != t.col {
            a[(t.col, t.row)] += v;
        }
    }
    let eig = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| SpectralError::Shape(format!("cotangent Laplacian: {e:?}")))?;
    let (u, w) = (eig.U(), eig.S().column_vector());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| w[i].total_cmp(&w[j]).then(i.cmp(&j)));
    order.truncate(k);
    let basis = ordered(n, &order, |i, j| u[(i, j)] / mass[i].sqrt(), |j| w[j]);
    Ok(LaplaceBeltrami {
        basis,
        mass: mass.to_vec(),
    })
}

/// The cotangent stiffness matrix W plus σM, lower triangle, as triplets.
fn shifted_stiffness(mesh: &TriMesh, mass: &[f64], sigma: f64) -> Vec<Triplet<usize, usize, f64>> {
    let mut entries = Vec::with_capacity(mesh.triangle_count() * 6 + mass.len());
    let mut diagonal: Vec<f64> = mass.iter().map(|m| sigma * m).collect();
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let p = mesh.corners(t);
        for c in 0..3 {
            // The angle at corner c is opposite the edge (c+1, c+2).
            let (i, j) = (tri[(c + 1) % 3] as usize, tri[(c + 2) % 3] as usize);
            let u = isoscope_mesh::trimesh::sub(p[(c + 1) % 3], p[c]);
            let v = isoscope_mesh::trimesh::sub(p[(c + 2) % 3], p[c]);
            let s = isoscope_mesh::trimesh::norm(isoscope_mesh::trimesh::cross(u, v));
            // A degenerate triangle contributes nothing (its cotangents are unbounded).
            if s.is_nan() || s <= 0.0 || i == j {
                continue;
            }
            let w = 0.5 * isoscope_mesh::trimesh::dot(u, v) / s;
            let (r, col) = if i > j { (i, j) } else { (j, i) };
            entries.push(Triplet::new(r, col, -w));
            diagonal[i] += w;
            diagonal[j] += w;
        }
    }
    entries.extend(
        diagonal
            .iter()
            .enumerate()
            .map(|(i, &d)| Triplet::new(i, i, d)),
    );
    entries
}

/// M^½ (W + σM)⁻¹ M^½ as an operator for the Krylov solver.
#[derive(Debug)]
struct ShiftInvert {
    llt: Llt<usize, f64>,
    /// √M per vertex.
    root: Vec<f64>,
}

impl ShiftInvert {
    fn new(mesh: &TriMesh, mass: &[f64], sigma: f64) -> Result<Self> {
        let n = mass.len();
        let triplets = shifted_stiffness(mesh, mass, sigma);
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .map_err(|e| SpectralError::Shape(format!("cotangent Laplacian: {e:?}")))?;
        let llt = matrix.sp_cholesky(Side::Lower).map_err(|e| {
            SpectralError::Shape(format!(
                "the cotangent Laplacian is not positive definite ({e:?}): a mesh with \
                 non-finite or degenerate coordinates"
            ))
        })?;
        let root = mass.iter().map(|m| m.sqrt()).collect();
        Ok(ShiftInvert { llt, root })
    }

    fn apply_block(&self, mut out: MatMut<'_, f64>, rhs: MatRef<'_, f64>) {
        for j in 0..rhs.ncols() {
            for i in 0..rhs.nrows() {
                out[(i, j)] = self.root[i] * rhs[(i, j)];
            }
        }
        self.llt.solve_in_place(out.as_mut());
        for j in 0..out.ncols() {
            for i in 0..out.nrows() {
                out[(i, j)] *= self.root[i];
            }
        }
    }
}

symmetric_lin_op!(ShiftInvert, |this| this.root.len());

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::shapes::icosphere;

    /// A unit icosphere with its vertices moved off the icosahedral pattern (by up to a fifth of
    /// an edge, back onto the sphere): exact multiplicities, which one Krylov start vector
    /// cannot resolve, become near ones, as on any scanned shape.
    fn jittered_sphere(frequency: usize) -> TriMesh {
        let mut mesh = icosphere(1.0, frequency).mesh;
        let mut state = 11u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let step = 0.4 / frequency as f64;
        for p in &mut mesh.positions {
            let q = [
                p[0] + step * next(),
                p[1] + step * next(),
                p[2] + step * next(),
            ];
            let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
            *p = [q[0] / r, q[1] / r, q[2] / r];
        }
        mesh
    }

    #[test]
    fn the_unit_spheres_spectrum_is_l_times_l_plus_one_with_multiplicity_2l_plus_one() {
        let sphere = jittered_sphere(12);
        let lb = laplace_beltrami(&sphere, 16, 1e-10).unwrap();
        let expected = [0.0, 2.0, 2.0, 2.0, 6.0, 6.0, 6.0, 6.0, 6.0];
        for (j, &e) in expected.iter().enumerate() {
            assert!(
                (lb.values()[j] - e).abs() < 0.02 * e.max(1.0),
                "λ_{j} = {} (expected {e})",
                lb.values()[j]
            );
        }
        // The next seven are 12 (l = 3).
        assert!(
            lb.values()[9..16].iter().all(|&v| (v - 12.0).abs() < 0.3),
            "{:?}",
            &lb.values()[9..16]
        );
    }

    #[test]
    fn the_eigenvectors_are_mass_orthonormal_and_the_first_is_constant() {
        let sphere = jittered_sphere(6);
        let lb = laplace_beltrami(&sphere, 10, 1e-10).unwrap();
        for a in 0..10 {
            for b in 0..10 {
                let dot: f64 = (0..lb.n())
                    .map(|p| lb.mass[p] * lb.vector(a)[p] * lb.vector(b)[p])
                    .sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-8, "⟨φ{a}, φ{b}⟩_M = {dot}");
            }
        }
        let first = lb.vector(0);
        let spread = first.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - first.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(spread < 1e-8, "the first eigenvector varies by {spread}");
    }

    #[test]
    fn block_lanczos_and_krylov_schur_give_the_same_pairs() {
        // 2,562 vertices, 60 pairs: block Lanczos runs (4 × 64 < n), near-multiple eigenvalues.
        let sphere = jittered_sphere(16);
        let k = 60;
        let block = laplace_beltrami_using(&sphere, k, 1e-10, Solver::BlockLanczos).unwrap();
        let krylov = laplace_beltrami_using(&sphere, k, 1e-10, Solver::KrylovSchur).unwrap();
        for j in 0..k {
            let (a, b) = (block.values()[j], krylov.values()[j]);
            assert!((a - b).abs() <= 1e-9 * (1.0 + b), "λ_{j}: {a} vs {b}");
        }
        // Each eigenvector the same up to sign where its eigenvalue is separated from the next
        // ones (the eigenspaces of near-multiple ones are the same, their bases need not be).
        let separated = |j: usize| {
            let v = krylov.values();
            (j == 0 || v[j] - v[j - 1] > 1e-3 * v[j])
                && (j + 1 == k || v[j + 1] - v[j] > 1e-3 * v[j])
        };
        let mut compared = 0;
        for j in (0..k).filter(|&j| separated(j)) {
            let dot: f64 = (0..block.n())
                .map(|p| block.mass[p] * block.vector(j)[p] * krylov.vector(j)[p])
                .sum();
            assert!(
                (dot.abs() - 1.0).abs() < 1e-8,
                "φ_{j}: ⟨block, Krylov⟩_M = {dot}"
            );
            compared += 1;
        }
        assert!(compared >= 1, "no separated eigenvalue to compare");
    }

    #[test]
    fn a_request_beyond_the_vertex_count_or_a_flat_mesh_is_an_error() {
        let sphere = icosphere(1.0, 2).mesh;
        let n = sphere.vertex_count();
        assert!(matches!(
            laplace_beltrami(&sphere, n + 1, 1e-10),
            Err(SpectralError::Request(_))
        ));
        let flat = TriMesh::new(vec![[0.0; 3]; 3], vec![[0, 1, 2]]);
        assert!(matches!(
            laplace_beltrami(&flat, 1, 1e-10),
            Err(SpectralError::Shape(_))
        ));
    }

    #[test]
    fn every_eigenpair_of_a_small_mesh_can_be_asked_for() {
        // The whole spectrum (the Krylov basis cannot exceed n): as ZoomOut asks of a mesh with
        // fewer vertices than its k_end.
        let sphere = jittered_sphere(1);
        let n = sphere.vertex_count();
        let lb = laplace_beltrami(&sphere, n, 1e-10).unwrap();
        assert_eq!(lb.k(), n);
        assert!(
            lb.values()[0].abs() < 1e-9 && lb.values()[1] > 1.0,
            "{:?}",
            &lb.values()[..3]
        );
        // Dense and Krylov agree where both apply (a mesh just above the switch).
        let larger = jittered_sphere(6);
        let k = larger.vertex_count().div_ceil(3) - 4;
        let krylov = laplace_beltrami(&larger, k - 1, 1e-10).unwrap();
        let dense = laplace_beltrami(&larger, k, 1e-10).unwrap();
        for j in 0..20 {
            assert!(
                (krylov.values()[j] - dense.values()[j]).abs() < 1e-8 * (1.0 + dense.values()[j])
            );
        }
    }
}
