//! Helpers shared by the analysis crate's integration tests.

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Shape, Topology, TriMesh, shapes};

/// The mesh's all-pairs geodesic distance matrix (CPU FIM), row-major n × n.
pub fn distances(mesh: &TriMesh) -> Vec<f32> {
    let topo = Topology::build(mesh);
    let fim = FimSolver::new(mesh, &topo, FimOptions::default());
    fim.all_pairs(&|_| {}).unwrap().as_slice().to_vec()
}

/// The creature's rest pose X and full-bend pose Y at about 1,500 vertices (the same numbering:
/// the truth is the identity), their vertex count and their distance matrices.
#[allow(dead_code)] // not every test binary that includes this module uses it
pub fn rest_and_bent() -> (Shape, Shape, usize, Vec<f32>, Vec<f32>) {
    let x = shapes::creature_with_vertices(1500, 0.0);
    let y = shapes::creature_with_vertices(1500, 1.0);
    let n = x.mesh.vertex_count();
    let (dx, dy) = (distances(&x.mesh), distances(&y.mesh));
    (x, y, n, dx, dy)
}

/// The vertices of the right front quarter of the creature's rest pose (x > 0, y above the
/// mean): the part the refinement tests send to its mirror twin.
#[allow(dead_code)] // not every test binary that includes this module uses it
pub fn quarter(mesh: &TriMesh) -> Vec<bool> {
    let n = mesh.vertex_count();
    let mean_y = mesh.positions.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    mesh.positions
        .iter()
        .map(|p| p[0] > 0.0 && p[1] > mean_y)
        .collect()
}
