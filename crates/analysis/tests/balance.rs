//! The balanced refinement: a map of the creature's rest pose to its bent pose (truth: identity)
//! that crowds a disc of X onto a fifth of its radius, leaving a ring of Y bare, is spread out
//! again — better than by the local refinement alone, whose anchors stay where the crowded map
//! put them — and the truth stays (nearly) where it is.

use isoscope_analysis::{
    BalanceOptions, LocalRefineOptions, map_error, refine_balanced, refine_locally,
};
use isoscope_mesh::VertexAreaKind;

mod common;

use common::rest_and_bent;

/// How far toward the disc's centre [`crowded`] moves its images (0.2: to a fifth of the way out).
const SHRINK: f32 = 0.2;
/// The crowded disc's radius, relative to √area.
const RADIUS: f32 = 0.8;

/// The truth with every vertex p within `radius` of `centre` sent to the vertex about `SHRINK`
/// of the way from the centre to p: the disc crowded onto a fifth of its radius.
fn crowded(d: &[f32], n: usize, centre: usize, radius: f32) -> Vec<u32> {
    let row = |p: usize| &d[p * n..(p + 1) * n];
    (0..n)
        .map(|p| {
            let r = row(centre)[p];
            if r > radius {
                return p as u32;
            }
            let half = r * SHRINK;
            (0..n)
                .min_by(|&a, &b| {
                    let off = |q: usize| (row(centre)[q] - half).abs() + (row(p)[q] - half).abs();
                    off(a).total_cmp(&off(b))
                })
                .expect("a vertex") as u32
        })
        .collect()
}

/// The fraction of Y's vertices farther than `radius` from every image of `map`.
fn bare(d: &[f32], n: usize, map: &[u32], radius: f32) -> f64 {
    let mut hit = vec![false; n];
    map.iter().for_each(|&q| hit[q as usize] = true);
    let images: Vec<usize> = (0..n).filter(|&q| hit[q]).collect();
    let far = (0..n)
        .filter(|&q| images.iter().all(|&i| d[q * n + i] > radius))
        .count();
    far as f64 / n as f64
}

#[test]
fn a_crowded_map_is_spread_out_and_the_truth_stays() {
    let (x, y, n, dx, dy) = rest_and_bent();
    let (wx, wy) = (
        x.mesh.vertex_areas(VertexAreaKind::Barycentric),
        y.mesh.vertex_areas(VertexAreaKind::Barycentric),
    );
    let (area_x, area_y) = (x.mesh.total_area(), y.mesh.total_area());
    let truth: Vec<u32> = (0..n as u32).collect();
    let local = LocalRefineOptions::default();
    let options = BalanceOptions::default();
    let unit = area_y.sqrt() as f32;

    // The disc around the vertex farthest from vertex 0 (a tip of the creature).
    let centre = (0..n)
        .max_by(|&a, &b| dy[a].total_cmp(&dy[b]))
        .expect("a vertex");
    let start = crowded(&dx, n, centre, RADIUS * unit);
    let error = |map: &[u32]| map_error(&dy, n, area_y, map, &truth, None).unwrap().mean;
    let locally = refine_locally(&dx, n, &dy, n, start.clone(), local);
    let balanced = refine_balanced(
        (&dx, &wx),
        (&dy, &wy),
        start.clone(),
        area_x,
        (local, options),
    );
    let hole = 0.03 * unit;
    eprintln!(
        "crowded disc: mean error {:.4} (bare {:.3}), local refinement {:.4} ({:.3}), balanced {:.4} ({:.3})",
        error(&start),
        bare(&dy, n, &start, hole),
        error(&locally),
        bare(&dy, n, &locally, hole),
        error(&balanced),
        bare(&dy, n, &balanced, hole),
    );
    assert!(
        error(&start) > 0.02,
        "the map is not crowded: {}",
        error(&start)
    );
    assert!(
        error(&balanced) < 0.5 * error(&locally),
        "balanced {} against the local refinement's {}",
        error(&balanced),
        error(&locally)
    );
    // Measured: 0.164 mean error (46.5 % of Y bare), 0.134 (22.4 %) after the local refinement,
    // 0.018 (0.1 %) balanced.
    assert!(
        bare(&dy, n, &balanced, hole) < 0.6 * bare(&dy, n, &locally, hole),
        "balanced leaves more of Y bare than the local refinement"
    );

    // The truth is left (nearly) as it is.
    let kept = refine_balanced(
        (&dx, &wx),
        (&dy, &wy),
        truth.clone(),
        area_x,
        (local, options),
    );
    assert!(error(&kept) < 0.01, "the truth moved to {}", error(&kept));

    // Off: the local refinement alone.
    let off = BalanceOptions {
        rounds: 0,
        ..options
    };
    let alone = refine_balanced((&dx, &wx), (&dy, &wy), start, area_x, (local, off));
    assert_eq!(alone, locally);
}
