//! Helpers shared by the analysis crate's integration tests.

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Topology, TriMesh};

/// The mesh's all-pairs geodesic distance matrix (CPU FIM), row-major n × n.
pub fn distances(mesh: &TriMesh) -> Vec<f32> {
    let topo = Topology::build(mesh);
    let fim = FimSolver::new(mesh, &topo, FimOptions::default());
    fim.all_pairs(&|_| {}).unwrap().as_slice().to_vec()
}
