//! Orientation repair of a map X → Y: the parts of it that are the mirror image of the truth
//! are composed with Y's own symmetry.
//!
//! D_g cannot tell a map from its mirror image: an intrinsic left/right reflection s_Y of Y
//! keeps every geodesic distance, so π and s_Y∘π distort alike, and the spectral search returns
//! either (each about half the time on symmetric classes). Nor can it always tell a map mirrored
//! in part — the arms on their twins, the legs right — from the truth: where two poses are not
//! isometric the refinements settle there. Orientation tells them apart ([`crate::orientation`]):
//! the truth keeps the surfaces' orientation everywhere, a mirrored part reverses it.
//!
//! So the map is cut into patches — the geodesic Voronoi cells of [`PATCHES`] farthest points of
//! X, each a piece of a limb or of the torso — and each patch whose triangles' images are mostly
//! reversed (area-weighted vote below −[`REVERSED_VOTE`]) is carried over by s_Y: π(p) ←
//! s_Y(π(p)) for its vertices. A map mirrored as a whole has every patch reversed and is
//! replaced by s_Y∘π; one mirrored in part has only those parts moved. Patches near the vote's
//! zero (the symmetry plane, undecided or folded parts) stay. The caller sharpens the result
//! locally ([`crate::local_refine`]), which also mends the seams between moved and kept patches.
//!
//! No distortion test follows: the decision is the orientation's, the one cue that sees it.

use rayon::prelude::*;

use crate::distance_refine::farthest_points;
use crate::orientation::Orientation;
use crate::symmetry::distinct_fraction;

/// Patches the map is cut into (geodesic Voronoi cells of farthest points on X).
pub const PATCHES: usize = 64;

/// A patch is reversed when its area-weighted orientation vote (kept − reversed) / decided is
/// below −this: clearly mirrored, not merely noisy (a right map's patches vote 0.5–1 where the
/// two poses stretch the surface, a folded patch near 0).
pub const REVERSED_VOTE: f64 = 0.2;

/// The patch of every vertex of X: the index of its nearest of `count` farthest points (by D_X).
pub fn patches(dx: &[f32], nx: usize, count: usize) -> Vec<u32> {
    let centres = farthest_points(dx, nx, count.min(nx));
    (0..nx)
        .into_par_iter()
        .map(|p| {
            let mut best = (f32::INFINITY, 0u32);
            for (i, &c) in centres.iter().enumerate() {
                let d = dx[c * nx + p];
                if d < best.0 {
                    best = (d, i as u32);
                }
            }
            best.1
        })
        .collect()
}

/// Each patch's orientation vote under `map`: (kept − reversed) / decided area, in [−1, 1]
/// (0 where nothing is decided); a triangle counts in the patch of its first vertex.
pub fn patch_votes(orientation: &Orientation<'_>, patch: &[u32], map: &[u32]) -> Vec<f64> {
    let count = patch.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let (mut signed, mut total) = (vec![0.0f64; count], vec![0.0f64; count]);
    let triangles = &orientation.source().triangles;
    for (t, s) in orientation.signed_areas(map).into_iter().enumerate() {
        let c = patch[triangles[t][0] as usize] as usize;
        signed[c] += s;
        total[c] += s.abs();
    }
    signed
        .iter()
        .zip(&total)
        .map(|(&s, &t)| if t > 0.0 { s / t } else { 0.0 })
        .collect()
}

/// Per patch, whether it is reversed (vote below −[`REVERSED_VOTE`]).
fn reversed(votes: &[f64]) -> Vec<bool> {
    votes.iter().map(|&v| v < -REVERSED_VOTE).collect()
}

/// Whether any patch of `map` is reversed (vote below −[`REVERSED_VOTE`]).
pub fn any_reversed(votes: &[f64]) -> bool {
    reversed(votes).contains(&true)
}

/// Whether a symmetry map found for the repair can be trusted: it reverses the shape's
/// orientation (`reverses`, as a reflection does: a map collapsed towards the identity keeps
/// it), its distortion (relative to the mean distance) is at most [`MAX_SYMMETRY_DISTORTION`],
/// and at least [`MIN_DISTINCT`] of the vertices are the image of some vertex (a reflection is a
/// bijection; a failed search folds the shape onto part of itself).
pub fn plausible(distortion: f64, map: &[u32], reverses: bool) -> bool {
    reverses && distortion <= MAX_SYMMETRY_DISTORTION && distinct_fraction(map) >= MIN_DISTINCT
}

/// See [`plausible`]: on the tuning half, right symmetry maps distorted 0.004 (cat0) to 0.088
/// (cat4), a failed search on cat10 0.23.
pub const MAX_SYMMETRY_DISTORTION: f64 = 0.15;

/// See [`plausible`]: right symmetry maps of the tuning half hit 0.5–0.7 of the vertices.
pub const MIN_DISTINCT: f64 = 0.45;

/// `map` with every reversed patch carried over by X's symmetry `symmetry_x` before the map:
/// π(p) ← π(s_X(p)) (module doc), and how many patches moved.
pub fn repair_before(
    votes: &[f64],
    patch: &[u32],
    map: &[u32],
    symmetry_x: &[u32],
) -> (Vec<u32>, usize) {
    let reversed = reversed(votes);
    let repaired = (0..map.len())
        .map(|p| {
            if reversed[patch[p] as usize] {
                map[symmetry_x[p] as usize]
            } else {
                map[p]
            }
        })
        .collect();
    (repaired, reversed.iter().filter(|&&r| r).count())
}

/// `map` with every reversed patch carried over by Y's symmetry `symmetry_y` (module doc), and
/// how many patches moved.
pub fn repair(votes: &[f64], patch: &[u32], map: &[u32], symmetry_y: &[u32]) -> (Vec<u32>, usize) {
    let reversed = reversed(votes);
    let repaired = map
        .iter()
        .zip(patch)
        .map(|(&q, &c)| {
            if reversed[c as usize] {
                symmetry_y[q as usize]
            } else {
                q
            }
        })
        .collect();
    (repaired, reversed.iter().filter(|&&r| r).count())
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::shapes;

    #[test]
    fn a_mirrored_map_is_repaired_whole_and_a_right_one_is_left() {
        let s = shapes::creature_with_vertices(1500, 0.0);
        let n = s.mesh.vertex_count();
        // Distances good enough for patches: straight-line distances.
        let p = &s.mesh.positions;
        let d: Vec<f32> = (0..n * n)
            .map(|i| {
                let (a, b) = (p[i / n], p[i % n]);
                ((0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>()).sqrt() as f32
            })
            .collect();
        let o = Orientation::new(&s.mesh, &s.mesh);
        let patch = patches(&d, n, PATCHES);
        let identity: Vec<u32> = (0..n as u32).collect();
        let votes = patch_votes(&o, &patch, &identity);
        assert!(votes.iter().all(|&v| v > 0.99), "{votes:?}");
        assert!(!any_reversed(&votes));
        // The mirror image, wholly reversed: every patch moves and the map becomes the identity.
        let votes = patch_votes(&o, &patch, &s.symmetry);
        assert!(any_reversed(&votes));
        let (fixed, moved) = repair(&votes, &patch, &s.symmetry, &s.symmetry);
        assert_eq!(fixed, identity);
        assert!(moved >= PATCHES * 9 / 10, "{moved} patches moved");
        // Mirrored in part: one side (x < 0) mirrored, the other right; only the mirrored
        // patches move back.
        let half: Vec<u32> = (0..n)
            .map(|v| {
                if p[v][0] < 0.0 {
                    s.symmetry[v]
                } else {
                    v as u32
                }
            })
            .collect();
        let votes = patch_votes(&o, &patch, &half);
        let (fixed, _) = repair(&votes, &patch, &half, &s.symmetry);
        let right = fixed
            .iter()
            .enumerate()
            .filter(|&(v, &q)| q == v as u32)
            .count();
        assert!(right as f64 > 0.9 * n as f64, "{right} of {n} right");
    }
}
