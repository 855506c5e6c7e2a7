//! Eigensolver benchmark: top-20 eigenpairs of real geodesic distance matrices (generated
//! creatures, all-pairs distances in fast-marching order, symmetrised) with 1 and 2 threads,
//! reading the upper triangle (the default) and every row (the plain product, the baseline),
//! beside one dense symmetric decomposition of the smallest matrix in the same run.
//!
//! `cargo bench -p isoscope-spectral --bench eigen [-- SIZES]` (default 2000,5000,20000; a 20k
//! matrix takes 1.6 GB and about 35 s to compute on 2 cores).

mod common;

use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Topology, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, Traversal, top_k};

fn main() {
    let (sizes, _) = common::sizes_and_args(&[2000, 5000, 20000]);
    println!(
        "| mesh | n | threads | top-20, upper triangle (s) | top-20, every row (s) | ratio | dense eigendecomposition (s) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (i, target) in sizes.iter().enumerate() {
        let shape = shapes::creature_with_vertices(*target, 0.5);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
        let d = common::all_pairs(&solver);
        let op = DistanceOperator::new(d.as_slice(), n, Kernel::Raw).unwrap();
        let dense = if i == 0 {
            let t = Instant::now();
            let m = faer::Mat::<f64>::from_fn(n, n, |a, b| d.get(a, b) as f64);
            let _ = m.self_adjoint_eigen(faer::Side::Lower).unwrap();
            format!("{:.2}", t.elapsed().as_secs_f64())
        } else {
            "–".into()
        };
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let time = |traversal| {
                let op = op.reading(traversal);
                let t = Instant::now();
                let sp = pool.install(|| top_k(&op, 20, 1e-10).unwrap());
                let s = t.elapsed().as_secs_f64();
                (s, sp)
            };
            let (upper, a) = time(Traversal::Upper);
            let (rows, b) = time(Traversal::Rows);
            // Same eigenvalues either way (the two products differ only in rounding).
            for (x, y) in a.values.iter().zip(&b.values) {
                assert!((x - y).abs() <= 1e-6 * x.abs().max(1.0), "{x} vs {y}");
            }
            println!(
                "| creature | {n} | {threads} | {upper:.2} | {rows:.2} | {:.2} | {} |",
                rows / upper,
                if threads == 1 { dense.as_str() } else { "" }
            );
        }
    }
}
