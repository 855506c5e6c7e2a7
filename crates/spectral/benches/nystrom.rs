//! Nyström benchmark: top-20 eigenpairs of a creature's D_g from m landmark rows (geodesic
//! farthest-point samples) against the exact top-20 of the full matrix, both in the same run:
//! times of each stage, eigenvalue errors and the principal angles between the subspaces.
//!
//! `cargo bench -p isoscope-spectral --bench nystrom [-- SIZES [M]]` (default 20000,50000 and
//! m = 500; the exact baseline at 50k needs a 10 GB matrix and about three minutes of fast
//! marching on 2 cores).

mod common;

use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver, geodesic_fps_rows};
use isoscope_mesh::{Topology, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, nystrom, subspace_cosines, top_k};

const K: usize = 20;

fn main() {
    let (sizes, args) = common::sizes_and_args(&[20000, 50000]);
    let m: usize = args.get(1).map_or(500, |s| s.parse().expect("landmarks"));
    println!(
        "| n | m | landmarks and their rows (FPS) s | Nyström solve s | Nyström total s | exact: all pairs s | exact: top-20 s | exact total s | ratio | max eigenvalue error, top 10 / 20 | smallest subspace cosine, top 5 / 10 / 20 | largest principal angle, top 10 / 20 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for target in sizes {
        let shape = shapes::creature_with_vertices(target, 0.5);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());

        // The sampling's own fields are the landmark rows (`spectrum --landmarks`); one march
        // per pick, serial.
        let t = Instant::now();
        let (landmarks, rows) = geodesic_fps_rows(&solver, m, 0, &|_| {});
        let fps = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let approx = nystrom(&rows, &landmarks, n, Kernel::Raw, K).expect("Nyström eigenpairs");
        let solve = t.elapsed().as_secs_f64();
        drop(rows);
        let nystrom_total = fps + solve;

        let t = Instant::now();
        let d = common::all_pairs(&solver);
        let all_pairs = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let op = DistanceOperator::new(d.as_slice(), n, Kernel::Raw).unwrap();
        let exact = top_k(&op, K, 1e-10).expect("exact eigenpairs");
        let eigen = t.elapsed().as_secs_f64();
        let exact_total = all_pairs + eigen;

        let cos = |k| smallest(&subspace_cosines(&approx, &exact, k));
        let angle = |k: usize| cos(k).clamp(-1.0, 1.0).acos().to_degrees();
        println!(
            "| {n} | {} | {fps:.2} | {solve:.2} | {nystrom_total:.2} | {all_pairs:.1} | {eigen:.2} | {exact_total:.1} | {:.1} | {:.2e} / {:.2e} | {:.6} / {:.6} / {:.6} | {:.3}° / {:.3}° |",
            landmarks.len(),
            exact_total / nystrom_total,
            eigenvalue_error(&approx, &exact, 10),
            eigenvalue_error(&approx, &exact, K),
            cos(5),
            cos(10),
            cos(K),
            angle(10),
            angle(K),
        );
    }
}

/// The largest relative error |λ̃ − λ| / |λ| over the first `k` eigenvalues.
fn eigenvalue_error(approx: &Spectrum, exact: &Spectrum, k: usize) -> f64 {
    approx
        .values
        .iter()
        .zip(&exact.values)
        .take(k)
        .map(|(a, e)| (a - e).abs() / e.abs())
        .fold(0.0, f64::max)
}

/// The smallest of a list of cosines (1 when empty).
fn smallest(c: &[f64]) -> f64 {
    c.iter().copied().fold(1.0, f64::min)
}
