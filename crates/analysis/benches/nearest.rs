//! Nearest-neighbour benchmark: the k-d tree search of the correspondence's maps against the
//! brute-force search it replaces (same result, asserted), on real spectral embeddings — two
//! poses of the generated creature, all-pairs geodesic distances by fast marching, top-20
//! eigenpairs — in the dimensions the correspondence uses (6–20 eigenvectors, scaled by √|λ| as
//! in its sign search, unscaled as in its functional-map refinement), X's points carried onto
//! Y's basis by the least-squares linear map under the true correspondence (the poses share
//! vertex ids), as the refinement's queries are; one and two threads.
//!
//! `cargo bench -p isoscope-analysis --bench nearest [-- VERTICES]` (default 5000).

use std::time::Instant;

use isoscope_analysis::embedding::Embedding;
use isoscope_analysis::nearest::{nearest, nearest_brute_force};
use isoscope_geodesic::{DistanceMatrix, FimOptions, FimSolver};
use isoscope_mesh::{Topology, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, Spectrum, top_k};

/// The top-20 spectrum of the creature at `pose` with about `vertices` vertices.
fn spectrum(vertices: usize, pose: f64) -> Spectrum {
    let shape = shapes::creature_with_vertices(vertices, pose);
    let topo = Topology::build(&shape.mesh);
    let n = shape.mesh.vertex_count();
    let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
    let all: Vec<u32> = (0..n as u32).collect();
    let mut d = DistanceMatrix::zeros(n, n).expect("memory for the matrix");
    solver.marching_rows_into(&all, d.as_mut_slice(), &|_| {});
    d.symmetrize();
    let op = DistanceOperator::new(d.as_slice(), n, Kernel::Raw).expect("square matrix");
    top_k(&op, 20, 1e-10).expect("eigenpairs")
}

/// The first `k` eigenvectors, unscaled (as the functional-map refinement searches them).
fn basis(s: &Spectrum, k: usize) -> Embedding {
    Embedding {
        n: s.n,
        k,
        coords: (0..s.n)
            .flat_map(|p| (0..k).map(move |j| s.vector(j)[p]))
            .collect(),
    }
}

/// X's points carried onto Y's coordinates: x ↦ x C with C the least-squares solution of
/// E_X C ≈ E_Y over the shared vertex ids (E_X's columns are orthogonal: C = G⁻¹ E_Xᵀ E_Y).
fn aligned(ex: &Embedding, ey: &Embedding) -> Embedding {
    let k = ex.k;
    let mut c = vec![0.0; k * k];
    for p in 0..ex.n {
        let (u, v) = (ex.point(p), ey.point(p));
        for i in 0..k {
            for j in 0..k {
                c[i * k + j] += u[i] * v[j];
            }
        }
    }
    for i in 0..k {
        let g: f64 = (0..ex.n).map(|p| ex.point(p)[i].powi(2)).sum();
        c[i * k..(i + 1) * k].iter_mut().for_each(|v| *v /= g);
    }
    ex.transformed(&c)
}

fn main() {
    let vertices: usize = std::env::args()
        .skip(1)
        .find(|a| a != "--bench")
        .map_or(5000, |s| s.parse().expect("vertex count"));
    let (x, y) = (spectrum(vertices, 0.0), spectrum(vertices, 0.5));
    println!("| n → n | embedding | k | threads | brute force (s) | k-d tree (s) | ratio |");
    println!("|---|---|---|---|---|---|---|");
    for (name, k) in [("scaled", 6), ("scaled", 10), ("unscaled", 20)] {
        let (ex, ey) = match name {
            "scaled" => (
                Embedding::from_spectrum(&x, k),
                Embedding::from_spectrum(&y, k),
            ),
            _ => (basis(&x, k), basis(&y, k)),
        };
        let ex = aligned(&ex, &ey);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            let time = |f: &(dyn Fn() -> Vec<u32> + Sync)| {
                let t = Instant::now();
                let r = pool.install(f);
                (t.elapsed().as_secs_f64(), r)
            };
            let (brute, a) = time(&|| nearest_brute_force(&ex, &ey));
            let (tree, b) = time(&|| nearest(&ex, &ey));
            assert_eq!(a, b, "the tree and the brute force disagree");
            println!(
                "| {} → {} | {name} | {k} | {threads} | {brute:.3} | {tree:.3} | {:.1} |",
                x.n,
                y.n,
                brute / tree
            );
        }
    }
}
