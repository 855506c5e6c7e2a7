//! Top-k eigenpairs against analytic and dense references, and the sign convention's
//! independence of vertex order.

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Topology, TriMesh, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, top_k};

/// Euclidean distances of points: an exactly known kernel spectrum.
fn euclidean(points: &[[f64; 3]]) -> Vec<f32> {
    let n = points.len();
    let mut d = vec![0.0f32; n * n];
    for i in 0..n {
        for j in 0..n {
            let (p, q) = (points[i], points[j]);
            d[i * n + j] = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                .sqrt() as f32;
        }
    }
    d
}

/// The symmetrised all-pairs FIM matrix of a mesh.
fn geodesic_matrix(mesh: &TriMesh) -> Vec<f32> {
    let topo = Topology::build(mesh);
    let fim = FimSolver::new(mesh, &topo, FimOptions::default());
    fim.all_pairs(&|_| {}).unwrap().as_slice().to_vec()
}

#[test]
fn mds_of_planar_points_has_the_scatter_matrix_eigenvalues() {
    // −½J(D∘D)J = X̄X̄ᵀ for Euclidean distances, whose non-zero eigenvalues are those of the
    // scatter matrix X̄ᵀX̄: for a flat square grid, two equal ones and then zero.
    let plane = shapes::plane(2.0, 20).mesh;
    let pts = &plane.positions;
    let n = pts.len();
    let d = euclidean(pts);
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n as f64;
    let sxx: f64 = pts.iter().map(|p| (p[0] - mx).powi(2)).sum();
    let op = DistanceOperator::new(&d, n, Kernel::Mds).unwrap();
    let sp = top_k(&op, 3, 1e-12).unwrap();
    for j in 0..2 {
        let rel = (sp.values[j] - sxx).abs() / sxx;
        assert!(rel < 1e-5, "eigenvalue {j}: {} vs {sxx}", sp.values[j]);
    }
    assert!(sp.values[2].abs() < 1e-5 * sxx, "{:?}", sp.values);
}

#[test]
fn top_k_matches_a_dense_decomposition_of_a_geodesic_matrix() {
    let shape = shapes::creature_with_vertices(700, 0.5);
    let n = shape.mesh.vertex_count();
    let d = geodesic_matrix(&shape.mesh);
    let k = 12;
    let op = DistanceOperator::new(&d, n, Kernel::Raw).unwrap();
    let sp = top_k(&op, k, 1e-12).unwrap();
    let dense = faer::Mat::<f64>::from_fn(n, n, |i, j| d[i * n + j] as f64);
    let eig = dense.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let mut want: Vec<f64> = (0..n).map(|i| eig.S()[i]).collect();
    want.sort_by(|a, b| b.abs().total_cmp(&a.abs()));
    for j in 0..k {
        let rel = (sp.values[j] - want[j]).abs() / want[0].abs();
        assert!(rel < 1e-9, "λ{j}: {} vs {}", sp.values[j], want[j]);
        let v = sp.vector(j);
        let norm: f64 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-9);
        let res: f64 = (0..n)
            .map(|i| {
                let dv: f64 = (0..n).map(|c| d[i * n + c] as f64 * v[c]).sum();
                (dv - sp.values[j] * v[i]).powi(2)
            })
            .sum::<f64>()
            .sqrt();
        assert!(res < 1e-7 * want[0].abs(), "residual of pair {j}: {res}");
    }
    // The Perron vector comes first, positive everywhere; D_g is indefinite.
    assert!(sp.values[0] > 0.0 && sp.vector(0).iter().all(|&x| x > 0.0));
    assert!(sp.values.iter().any(|&l| l < 0.0));
}

#[test]
fn renumbering_vertices_permutes_eigenvectors_and_keeps_signs() {
    let shape = shapes::creature_with_vertices(500, 0.0);
    let n = shape.mesh.vertex_count();
    let d = geodesic_matrix(&shape.mesh);
    // New vertex i is old vertex perm[i].
    let perm: Vec<usize> = (0..n).map(|i| (i * 7919 + 13) % n).collect();
    let mut seen = vec![false; n];
    perm.iter().for_each(|&p| seen[p] = true);
    assert!(seen.iter().all(|&s| s), "not a permutation");
    let dp: Vec<f32> = (0..n * n)
        .map(|x| d[perm[x / n] * n + perm[x % n]])
        .collect();
    let k = 8;
    let a = top_k(
        &DistanceOperator::new(&d, n, Kernel::Raw).unwrap(),
        k,
        1e-12,
    )
    .unwrap();
    let b = top_k(
        &DistanceOperator::new(&dp, n, Kernel::Raw).unwrap(),
        k,
        1e-12,
    )
    .unwrap();
    let mut checked = 0;
    for j in 0..k {
        assert!((a.values[j] - b.values[j]).abs() < 1e-9 * a.values[0].abs());
        // Nearly repeated eigenvalues (the creature is mirror-symmetric) only fix a subspace.
        let gap = (0..k)
            .filter(|&i| i != j)
            .map(|i| (a.values[i] - a.values[j]).abs())
            .fold(f64::INFINITY, f64::min);
        if gap < 1e-3 * a.values[0].abs() {
            continue;
        }
        let err = (0..n)
            .map(|i| (b.vector(j)[i] - a.vector(j)[perm[i]]).abs())
            .fold(0.0f64, f64::max);
        assert!(
            err < 1e-6,
            "eigenvector {j} differs after renumbering by {err}"
        );
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} well-separated eigenpairs");
}

#[test]
fn bad_requests_are_errors() {
    let d = vec![0.0f32, 1.0, 1.0, f32::INFINITY];
    assert!(DistanceOperator::new(&d, 2, Kernel::Raw).is_err());
    assert!(DistanceOperator::new(&d[..3], 2, Kernel::Raw).is_err());
    let ok = vec![0.0f32, 1.0, 1.0, 0.0];
    let op = DistanceOperator::new(&ok, 2, Kernel::Raw).unwrap();
    assert!(top_k(&op, 3, 1e-12).is_err());
    assert!(top_k(&op, 0, 1e-12).is_err());
}

#[test]
fn nystrom_from_landmark_rows_approximates_the_exact_top_eigenpairs() {
    let shape = shapes::creature_with_vertices(1500, 0.5);
    let n = shape.mesh.vertex_count();
    let d = geodesic_matrix(&shape.mesh);
    let exact = top_k(
        &DistanceOperator::new(&d, n, Kernel::Raw).unwrap(),
        10,
        1e-12,
    )
    .unwrap();
    let topo = Topology::build(&shape.mesh);
    let fim = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
    let mut report = Vec::new();
    for m in [50usize, 200] {
        let landmarks = isoscope_geodesic::geodesic_fps(&fim, m, 0);
        let rows: Vec<f32> = landmarks
            .iter()
            .flat_map(|&l| d[l as usize * n..(l as usize + 1) * n].to_vec())
            .collect();
        let approx = isoscope_spectral::nystrom(&rows, &landmarks, n, Kernel::Raw, 10).unwrap();
        let rel: Vec<f64> = (0..10)
            .map(|j| (approx.values[j] - exact.values[j]).abs() / exact.values[j].abs())
            .collect();
        let cos = isoscope_spectral::subspace_cosines(&exact, &approx, 5);
        eprintln!("Nyström m = {m}: eigenvalue rel. errors {rel:?}, subspace cosines {cos:.4?}");
        report.push((rel, cos));
    }
    let (rel, cos) = &report[1];
    // m = 200: the Perron pair within 0.1 %, the first five within 1 %, the subspace close.
    assert!(rel[0] < 1e-3, "{rel:?}");
    assert!(rel[..5].iter().all(|&r| r < 0.01), "{rel:?}");
    // No spurious eigenvalue among the first ten (an ill-conditioned W⁺ creates them).
    assert!(rel.iter().all(|&r| r < 0.05), "{rel:?}");
    assert!(cos[4] > 0.999, "{cos:?}");
    // More landmarks, no worse.
    assert!(report[1].1[4] >= report[0].1[4] - 1e-9);
}

#[test]
fn the_spectrum_is_the_same_bit_for_bit_on_one_thread_and_on_several() {
    // Large enough for block Lanczos (the default solver), a geodesic matrix of a creature.
    let mesh = shapes::creature_with_vertices(600, 0.5).mesh;
    let n = mesh.vertex_count();
    let d = geodesic_matrix(&mesh);
    let op = DistanceOperator::new(&d, n, Kernel::Raw).unwrap();
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| top_k(&op, 20, 1e-10).unwrap())
    };
    let one = on(1);
    for threads in [2, 3] {
        assert_eq!(one, on(threads), "{threads} threads changed the spectrum");
    }
}
