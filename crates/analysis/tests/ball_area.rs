//! Geodesic ball areas against their analytic values: a flat patch reads 1 inside and ½ on a
//! straight boundary, a sphere 2(1 − cos r)/r² at radius r (unit radius); a map that keeps every
//! vertex has no mismatch, one that shifts the patch does.

use isoscope_analysis::BallAreas;
use isoscope_analysis::ball_area::BALL_RADII;
use isoscope_mesh::{VertexAreaKind, shapes};

mod common;

use common::distances;

/// The three largest radii: the smaller ones hold too few vertices at these resolutions.
const LARGE: std::ops::Range<usize> = 2..5;

#[test]
fn a_flat_patch_reads_one_inside_and_a_half_on_its_edge() {
    let cells = 40;
    let patch = shapes::plane(2.0, cells);
    let mesh = &patch.mesh;
    let n = mesh.vertex_count();
    let balls = BallAreas::new(
        &distances(mesh),
        n,
        &mesh.vertex_areas(VertexAreaKind::Barycentric),
    );
    // The centre, and the middle of the edge y = −1 (vertex ids run along x, then y).
    let centre = (cells / 2) * (cells + 1) + cells / 2;
    let edge = cells / 2;
    for b in LARGE {
        let (inside, on_edge) = (balls.of(centre)[b], balls.of(edge)[b]);
        assert!(
            (inside - 1.0).abs() < 0.06,
            "radius {}: centre reads {inside}",
            BALL_RADII[b]
        );
        assert!(
            (on_edge - 0.5).abs() < 0.06,
            "radius {}: edge reads {on_edge}",
            BALL_RADII[b]
        );
    }
    // Identity: no mismatch; a map sliding every vertex 8 cells along x (clamped at the edge) moves
    // edge-like readings onto interior ones.
    assert_eq!(balls.mismatch(&balls, 0..n, |p| p), 0.0);
    let slide = |p: usize| {
        let (i, j) = (p % (cells + 1), p / (cells + 1));
        j * (cells + 1) + (i + 8).min(cells)
    };
    let slid = balls.mismatch(&balls, 0..n, slide);
    assert!(slid > 0.02, "sliding the patch mismatches only {slid}");
}

#[test]
fn a_sphere_reads_its_analytic_ball_areas() {
    let sphere = shapes::icosphere(1.0, 14);
    let mesh = &sphere.mesh;
    let n = mesh.vertex_count();
    let balls = BallAreas::new(
        &distances(mesh),
        n,
        &mesh.vertex_areas(VertexAreaKind::Barycentric),
    );
    let sqrt_area = mesh.total_area().sqrt();
    for b in LARGE {
        let r = BALL_RADII[b] * sqrt_area;
        let expected = 2.0 * (1.0 - r.cos()) / (r * r);
        let mean = (0..n).map(|p| balls.of(p)[b] as f64).sum::<f64>() / n as f64;
        assert!(
            (mean - expected).abs() < 0.03 * expected,
            "radius {r:.3}: mean {mean:.4}, analytic {expected:.4}"
        );
    }
    // Every vertex of a sphere is alike: the uniform weights read the same to within the mesh's
    // irregularity.
    let uniform = BallAreas::uniform(&distances(mesh), n, mesh.total_area());
    let apart = balls.mismatch(&uniform, 0..n, |p| p);
    assert!(apart < 0.05, "uniform weights read {apart} apart");
}
