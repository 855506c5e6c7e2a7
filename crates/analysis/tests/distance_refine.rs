//! Refinement by geodesic distances to anchors: a map of the creature's rest pose to its bent
//! pose (truth: identity) with one quarter of the body sent to its mirror twin, and the creature's
//! symmetry with one quarter left in place, are both repaired.

use isoscope_analysis::distance_refine::farthest_points;
use isoscope_analysis::{DistanceRefineOptions, map_error, refine_by_distances};
use isoscope_mesh::shapes;

mod common;

use common::{distances, quarter, rest_and_bent};

#[test]
fn a_quarter_sent_to_its_mirror_twin_is_mapped_back() {
    let (x, y, n, dx, dy) = rest_and_bent();
    let wrong = quarter(&x.mesh);
    let start: Vec<u32> = (0..n)
        .map(|p| if wrong[p] { x.symmetry[p] } else { p as u32 })
        .collect();
    let truth: Vec<u32> = (0..n as u32).collect();
    let area = y.mesh.total_area();
    let before = map_error(&dy, n, area, &start, &truth, Some(&y.symmetry)).unwrap();
    let refined = refine_by_distances(&dx, n, &dy, n, start, DistanceRefineOptions::default());
    let after = map_error(&dy, n, area, &refined, &truth, Some(&y.symmetry)).unwrap();
    eprintln!(
        "creature 0 → 1, {} of {n} vertices mirrored: mean error {:.4} → {:.4} ({:.1} % → {:.1} % within 0.25)",
        wrong.iter().filter(|&&w| w).count(),
        before.mean,
        after.mean,
        100.0 * before.within_quarter,
        100.0 * after.within_quarter
    );
    assert!(
        before.mean > 0.03,
        "the damaged map is not damaged: {}",
        before.mean
    );
    assert!(
        !after.flipped,
        "the refined map followed the damaged quarter"
    );
    // The bent pose is not exactly isometric to the rest pose: refining the true map itself
    // moves a third of the vertices to a neighbour, 0.015 mean error.
    assert!(
        after.mean <= 0.02,
        "mean error after refinement {}",
        after.mean
    );
    assert!(
        after.within_quarter >= 0.999,
        "{} within 0.25",
        after.within_quarter
    );
}

#[test]
fn a_symmetry_left_in_place_on_a_quarter_is_completed() {
    // The rest pose: its mesh is mirror-symmetric, so the truth is exact (the posed creature's
    // symmetry is only near-isometric: refining it moves vertices by 0.022 on average).
    let x = shapes::creature_with_vertices(1500, 0.0);
    let n = x.mesh.vertex_count();
    let d = distances(&x.mesh);
    let wrong = quarter(&x.mesh);
    let start: Vec<u32> = (0..n)
        .map(|p| if wrong[p] { p as u32 } else { x.symmetry[p] })
        .collect();
    let area = x.mesh.total_area();
    let before = map_error(&d, n, area, &start, &x.symmetry, None).unwrap();
    // Everything moved by the anchors: by default vertices whose new image is near their first
    // one keep the first, and here the wrong first images (the vertex itself) lie near the
    // mirror plane, close to the right ones.
    let options = DistanceRefineOptions {
        keep_within: 0.0,
        ..Default::default()
    };
    let refined = refine_by_distances(&d, n, &d, n, start, options);
    let after = map_error(&d, n, area, &refined, &x.symmetry, None).unwrap();
    eprintln!(
        "creature symmetry, a quarter left in place: mean error {:.4} → {:.4}",
        before.mean, after.mean
    );
    assert!(
        before.mean > 0.03,
        "the damaged map is not damaged: {}",
        before.mean
    );
    assert!(
        after.mean <= 0.002,
        "mean error after refinement {}",
        after.mean
    );
}

#[test]
fn farthest_points_are_distinct_and_start_farthest_from_vertex_zero() {
    let x = shapes::creature_with_vertices(800, 0.0);
    let n = x.mesh.vertex_count();
    let d = distances(&x.mesh);
    let points = farthest_points(&d, n, 50);
    assert_eq!(points.len(), 50);
    let mut sorted = points.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), 50, "repeated farthest points");
    let far = (0..n).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap();
    assert_eq!(d[points[0]], d[far]);
    // Each new point is at least as far from the earlier ones as any later point is.
    let gap = |k: usize| {
        points[..k]
            .iter()
            .map(|&a| d[a * n + points[k]])
            .fold(f32::INFINITY, f32::min)
    };
    for k in 2..50 {
        assert!(
            gap(k) <= gap(k - 1) + 1e-6,
            "sampling not farthest-first at {k}"
        );
    }
}
