//! The symmetry map on the procedural creature, whose exact mirror map is known.

use isoscope_analysis::{SymmetryOptions, map_error, symmetry_map};
use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Topology, shapes};
use isoscope_spectral::{DistanceOperator, Kernel, top_k};

#[test]
fn finds_the_creatures_mirror_symmetry_in_rest_and_half_bent_poses() {
    // The bent poses are only near-isometric (edge lengths change by up to 2 %), so the mirror
    // is less exact as the bend grows: the map's distortion in the rest pose is 0, at pose 0.5
    // the ground-truth mirror's own distortion is about 2 %.
    for pose in [0.0, 0.5] {
        let shape = shapes::creature_with_vertices(2000, pose);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let fim = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
        let dm = fim.all_pairs(&|_| {}).unwrap();
        let d = dm.as_slice();
        let spectrum = top_k(
            &DistanceOperator::new(d, n, Kernel::Raw).unwrap(),
            20,
            1e-10,
        )
        .unwrap();
        let sym = symmetry_map(
            d,
            &spectrum,
            Some(&shape.mesh),
            SymmetryOptions::for_symmetry(),
        )
        .unwrap();
        // shape.symmetry[v] is the vertex mirrored onto v: an involution, so also v's image.
        let err = map_error(
            d,
            n,
            shape.mesh.total_area(),
            &sym.map,
            &shape.symmetry,
            None,
        )
        .unwrap();
        eprintln!(
            "creature pose {pose} ({n} v): symmetry map mean error {:.4}, {:.1} % within 0.25, distortion {:.4}, ε {:.4}, signs {:?}",
            err.mean,
            100.0 * err.within_quarter,
            sym.distortion,
            sym.epsilon,
            sym.signs
        );
        assert!(err.mean <= 0.02, "pose {pose}: mean error {}", err.mean);
        // Not the identity.
        assert!(
            sym.map
                .iter()
                .enumerate()
                .filter(|&(p, &s)| p == s as usize)
                .count()
                < n / 4
        );
    }
}
