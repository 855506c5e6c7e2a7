//! Local refinement by distances to the nearest anchors: a map of the creature's rest pose to its
//! bent pose (truth: identity) scrambled locally — every vertex sent to a vertex a few rings
//! away — is sharpened back, and a map sent wholly to the mirror twin stays the mirror twin (a
//! local search keeps what the global steps decided).

use isoscope_analysis::{LocalRefineOptions, map_error, refine_locally};
use isoscope_mesh::shapes;

mod common;

use common::{distances, rest_and_bent};

/// `map` with every image replaced by a vertex of Y at a pseudo-random distance of up to
/// `radius` from it (deterministic).
fn scrambled(dy: &[f32], n: usize, map: &[u32], radius: f32) -> Vec<u32> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    map.iter()
        .map(|&q| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let row = &dy[q as usize * n..(q as usize + 1) * n];
            let near: Vec<u32> = (0..n as u32)
                .filter(|&r| row[r as usize] <= radius)
                .collect();
            near[(state % near.len() as u64) as usize]
        })
        .collect()
}

#[test]
fn a_locally_scrambled_map_is_sharpened_and_a_mirrored_one_stays_mirrored() {
    let (_, y, n, dx, dy) = rest_and_bent();
    let area = y.mesh.total_area();
    let truth: Vec<u32> = (0..n as u32).collect();
    let radius = (0.08 * area.sqrt()) as f32;
    let options = LocalRefineOptions::default();

    let start = scrambled(&dy, n, &truth, radius);
    let before = map_error(&dy, n, area, &start, &truth, None).unwrap();
    let refined = refine_locally(&dx, n, &dy, n, start, options);
    let after = map_error(&dy, n, area, &refined, &truth, None).unwrap();
    eprintln!(
        "creature 0 → 1 scrambled within {radius:.3}: mean error {:.4} → {:.4}",
        before.mean, after.mean
    );
    assert!(
        before.mean > 0.03,
        "the scrambled map is not scrambled: {}",
        before.mean
    );
    // Measured: 0.0525 → 0.0000 (every vertex back on its own; the global refinement by
    // distances to anchors leaves the true map itself at 0.015).
    assert!(
        after.mean <= 0.005,
        "mean error after local refinement {}",
        after.mean
    );

    // The same, starting from the mirror twin: sharpened, and still the twin.
    let twin: Vec<u32> = truth.iter().map(|&q| y.symmetry[q as usize]).collect();
    let start = scrambled(&dy, n, &twin, radius);
    let refined = refine_locally(&dx, n, &dy, n, start, options);
    let against_twin = map_error(&dy, n, area, &refined, &twin, None).unwrap();
    assert!(
        against_twin.mean <= 0.02,
        "the mirrored map drifted from the twin: {}",
        against_twin.mean
    );

    // Off: the map comes back unchanged.
    let off = LocalRefineOptions {
        anchors: 0,
        ..options
    };
    assert_eq!(refine_locally(&dx, n, &dy, n, twin.clone(), off), twin);
}

#[test]
fn rounds_that_revisit_only_the_vertices_due_give_the_map_of_full_rounds() {
    let x = shapes::creature_with_vertices(1200, 0.0);
    let y = shapes::creature_with_vertices(1200, 1.0);
    let n = x.mesh.vertex_count();
    let (dx, dy) = (distances(&x.mesh), distances(&y.mesh));
    let truth: Vec<u32> = (0..n as u32).collect();
    let radius = (0.1 * y.mesh.total_area().sqrt()) as f32;
    let start = scrambled(&dy, n, &truth, radius);
    let options = LocalRefineOptions::default();
    let together = refine_locally(&dx, n, &dy, n, start.clone(), options);
    // One round per call: every vertex is due in each.
    let one = LocalRefineOptions {
        rounds: 1,
        ..options
    };
    let mut apart = start;
    let mut calls = 0;
    loop {
        let next = refine_locally(&dx, n, &dy, n, apart.clone(), one);
        calls += 1;
        if next == apart || calls == options.rounds {
            apart = next;
            break;
        }
        apart = next;
    }
    assert!(calls > 2, "the scrambled map settled in {calls} rounds");
    assert_eq!(together, apart);
}
