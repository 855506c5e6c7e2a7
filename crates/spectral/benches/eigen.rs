//! Eigensolver benchmark: top-20 eigenpairs of real geodesic distance matrices (generated
//! creatures, all-pairs distances in fast-marching order, symmetrised, and any `.npy` matrices
//! named after the sizes) with 1 and 2 threads: block Lanczos (the default) against faer's
//! Krylov–Schur (the baseline, one vector a pass over the matrix), both reading the upper
//! triangle, with how far their answers differ; beside one dense symmetric decomposition of the
//! smallest creature in the same run.
//!
//! `cargo bench -p isoscope-spectral --bench eigen [-- SIZES [D.npy…]]` (default
//! 2000,5000,20000; a 20k matrix takes 1.6 GB and about 35 s to compute on 2 cores).

mod common;

use std::time::Instant;

use isoscope_geodesic::{DistanceMatrix, FimOptions, FimSolver};
use isoscope_mesh::{Topology, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, Solver, Spectrum, top_k_using};

fn main() {
    let (sizes, args) = common::sizes_and_args(&[2000, 5000, 20000]);
    let files: Vec<&String> = args.iter().filter(|a| a.ends_with(".npy")).collect();
    println!(
        "| matrix | n | threads | block Lanczos (s) | Krylov–Schur (s) | ratio | largest |Δλ| / |λ₁| | smallest |cos| | dense eigendecomposition (s) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut matrices: Vec<(String, DistanceMatrix)> = sizes
        .iter()
        .map(|&target| {
            let shape = shapes::creature_with_vertices(target, 0.5);
            let topo = Topology::build(&shape.mesh);
            let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
            ("creature".to_string(), common::all_pairs(&solver))
        })
        .collect();
    for f in files {
        let d = DistanceMatrix::read_npy(std::path::Path::new(f)).expect("a square .npy matrix");
        let name = std::path::Path::new(f)
            .file_name()
            .map_or(f.clone(), |s| s.to_string_lossy().into_owned());
        matrices.push((name, d));
    }
    for (i, (name, d)) in matrices.iter().enumerate() {
        let n = d.rows();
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
            let time = |solver| {
                let t = Instant::now();
                let sp = pool.install(|| top_k_using(&op, 20, 1e-10, solver).unwrap());
                (t.elapsed().as_secs_f64(), sp)
            };
            let (block, a) = time(Solver::BlockLanczos);
            let (krylov, b) = time(Solver::KrylovSchur);
            let (dl, cos) = agreement(&a, &b);
            println!(
                "| {name} | {n} | {threads} | {block:.3} | {krylov:.3} | {:.2} | {dl:.1e} | {cos:.6} | {} |",
                krylov / block,
                if threads == 1 { dense.as_str() } else { "" }
            );
        }
    }
}

/// The largest eigenvalue difference relative to |λ₁| and the smallest |cosine| between
/// corresponding eigenvectors of two spectra.
fn agreement(a: &Spectrum, b: &Spectrum) -> (f64, f64) {
    let scale = a.values[0].abs();
    let dl = a
        .values
        .iter()
        .zip(&b.values)
        .map(|(x, y)| (x - y).abs() / scale)
        .fold(0.0, f64::max);
    let cos = (0..a.k())
        .map(|j| {
            a.vector(j)
                .iter()
                .zip(b.vector(j))
                .map(|(x, y)| x * y)
                .sum::<f64>()
                .abs()
        })
        .fold(1.0, f64::min);
    (dl, cos)
}
