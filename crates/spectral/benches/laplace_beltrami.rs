//! Laplace–Beltrami benchmark: the first k eigenpairs (shift and invert) of a generated creature
//! and of any mesh files given, by faer's Krylov–Schur (the baseline) and by block Lanczos (the
//! default), with 1 and 2 threads, at tolerance 1e-10; block Lanczos's eigenvalues are compared
//! with Krylov–Schur's.
//!
//! `cargo bench -p isoscope-spectral --bench laplace_beltrami [-- K [MESH…]]` (default K 100;
//! without meshes, a generated 5,000-vertex creature).

use std::path::Path;
use std::time::Instant;

use isoscope_mesh::{RepairOptions, TriMesh, io::load, shapes};
use isoscope_spectral::{Solver, laplace_beltrami_using};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let k: usize = args.first().map_or(100, |s| s.parse().expect("K"));
    let mut meshes: Vec<(String, TriMesh)> = args
        .iter()
        .skip(1)
        .map(|path| {
            let loaded = load(Path::new(path), &RepairOptions::default()).expect("a mesh file");
            (path.clone(), loaded.mesh)
        })
        .collect();
    if meshes.is_empty() {
        let creature = shapes::creature_with_vertices(5000, 0.5).mesh;
        meshes.push(("creature".to_string(), creature));
    }
    println!(
        "| mesh | n | k | threads | solver | seconds | ratio to Krylov–Schur | largest |Δλ| / λ |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, mesh) in &meshes {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut base: Option<(f64, Vec<f64>)> = None;
            for solver in [Solver::KrylovSchur, Solver::BlockLanczos] {
                let t = Instant::now();
                let lb = pool
                    .install(|| laplace_beltrami_using(mesh, k, 1e-10, solver).expect("converges"));
                let s = t.elapsed().as_secs_f64();
                let (b, ref_values) = base.get_or_insert_with(|| (s, lb.values().to_vec()));
                let worst = lb
                    .values()
                    .iter()
                    .zip(ref_values.iter())
                    .skip(1)
                    .map(|(a, r)| (a - r).abs() / r.abs())
                    .fold(0.0, f64::max);
                println!(
                    "| {name} | {} | {k} | {threads} | {solver:?} | {s:.3} | {:.2} | {worst:.1e} |",
                    mesh.vertex_count(),
                    s / *b
                );
            }
        }
    }
}
