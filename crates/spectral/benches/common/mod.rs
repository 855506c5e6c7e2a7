//! Shared by the spectral benchmarks: the command line and the creatures' exact matrices.

use isoscope_geodesic::{DistanceMatrix, FimSolver};

/// The benchmark's arguments after `--`: the first is a comma-separated list of sizes (`default`
/// when absent); all of them are returned too, for the benchmark's own extras.
pub fn sizes_and_args(default: &[usize]) -> (Vec<usize>, Vec<String>) {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let sizes = args.first().map_or_else(
        || default.to_vec(),
        |s| s.split(',').map(|x| x.parse().expect("sizes")).collect(),
    );
    (sizes, args)
}

/// All pairs by one fast march per source, symmetrised: the exact matrix the eigenpairs are
/// measured on.
pub fn all_pairs(solver: &FimSolver) -> DistanceMatrix {
    let n = solver.vertex_count();
    let all: Vec<u32> = (0..n as u32).collect();
    let mut d = DistanceMatrix::zeros(n, n).expect("memory for the exact matrix");
    solver.marching_rows_into(&all, d.as_mut_slice(), &|_| {});
    d.symmetrize();
    d
}
