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
//! Where Y's symmetry map is far more distorted than X's ([`PREFER_X_RATIO`]), X's is composed
//! before the map instead, π(p) ← π(s_X(p)), except where that leaves a vertex in place while
//! s_Y moves it (a part doubled onto its twin, which only s_Y mends): [`repair_mixed`].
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
    carry_reversed(votes, patch, map, |p, _| map[symmetry_x[p] as usize])
}

/// `map` with each vertex p of a reversed patch sent to `image(p, π(p))` (the others kept), and
/// how many patches are reversed: what the repairs below share.
fn carry_reversed(
    votes: &[f64],
    patch: &[u32],
    map: &[u32],
    image: impl Fn(usize, usize) -> u32,
) -> (Vec<u32>, usize) {
    let reversed = reversed(votes);
    let repaired = (0..map.len())
        .map(|p| {
            if reversed[patch[p] as usize] {
                image(p, map[p] as usize)
            } else {
                map[p]
            }
        })
        .collect();
    (repaired, reversed.iter().filter(|&&r| r).count())
}

/// `map` with every reversed patch carried over by one of the two shapes' symmetries, chosen
/// per vertex p between a = s_Y(π(p)) and b = π(s_X(p)): b where `prefer_x` unless b leaves p
/// where it is while a moves it (b moves it under half as far, in `dy`: a part doubled onto its
/// twin, which only Y's symmetry mends); a otherwise. And how many patches moved.
pub fn repair_mixed(
    votes: &[f64],
    patch: &[u32],
    map: &[u32],
    (dy, ny): (&[f32], usize),
    (symmetry_y, symmetry_x): (&[u32], &[u32]),
    prefer_x: bool,
) -> (Vec<u32>, usize) {
    carry_reversed(votes, patch, map, |p, q| {
        let (a, b) = (symmetry_y[q], map[symmetry_x[p] as usize]);
        let moved = |v: u32| dy[q * ny + v as usize];
        if prefer_x && moved(b) >= 0.5 * moved(a) {
            b
        } else {
            a
        }
    })
}

/// X's symmetry is preferred by [`repair_mixed`] where Y's distorts D_g over this many times as
/// much (and both are [`plausible`]). A search of an asymmetric pose can settle on a part
/// reflected onto itself (TOSCA horse7's front legs, each onto itself: the pose stretched one
/// leg, so the true symmetry distorts D_g more; 0.12 against horse0's 0.006), and composing
/// with it leaves that part on the wrong side. Tuning half, against Y's symmetry alone: TOSCA
/// 83 pairs 0.0450 → 0.0425 mean error (13 better, 5 worse; horse0 → horse7 0.071 → 0.020,
/// cat8 → cat9 0.101 → 0.058), FAUST 96 pairs 0.0392 → 0.0395 (3 better, 3 worse); at 1.0 the
/// FAUST pairs whose two symmetries are alike (0.009–0.014) lost 0.003.
pub const PREFER_X_RATIO: f64 = 1.5;

/// A plausible symmetry map of Y distorting D_g at most this much is taken as right, and X's is
/// not searched for [`repair_mixed`] (0.2–0.4 s saved). Tuning half: right symmetry maps distort
/// 0.004–0.014 on poses near symmetric and up to 0.049 on asymmetric ones (FAUST tr_reg_004,
/// 0.026 mean error from the true symmetry); those reflecting a part onto itself 0.118 (TOSCA
/// horse7) and 0.136 (cat9). Against 0.03: FAUST 0.0382 → 0.0380 (2 pairs better, 3 worse),
/// TOSCA the same.
pub const RIGHT_SYMMETRY_DISTORTION: f64 = 0.05;

/// `map` with every reversed patch carried over by Y's symmetry `symmetry_y` (module doc), and
/// how many patches moved.
pub fn repair(votes: &[f64], patch: &[u32], map: &[u32], symmetry_y: &[u32]) -> (Vec<u32>, usize) {
    carry_reversed(votes, patch, map, |_, q| symmetry_y[q])
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::{Shape, TriMesh, shapes};

    /// Straight-line distances between the vertices (good enough for patches), row-major.
    fn straight_line_distances(mesh: &TriMesh) -> Vec<f32> {
        let (p, n) = (&mesh.positions, mesh.vertex_count());
        (0..n * n)
            .map(|i| {
                let (a, b) = (p[i / n], p[i % n]);
                ((0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>()).sqrt() as f32
            })
            .collect()
    }

    /// The shape's self-map that is its mirror where `mirrored(v)` and the identity elsewhere.
    fn mirrored_where(s: &Shape, mirrored: impl Fn(usize) -> bool) -> Vec<u32> {
        (0..s.mesh.vertex_count())
            .map(|v| if mirrored(v) { s.symmetry[v] } else { v as u32 })
            .collect()
    }

    /// How many vertices `map` leaves in place (all are right when the truth is the identity).
    fn in_place(map: &[u32]) -> usize {
        map.iter()
            .enumerate()
            .filter(|&(v, &q)| q == v as u32)
            .count()
    }

    #[test]
    fn a_mirrored_map_is_repaired_whole_and_a_right_one_is_left() {
        let s = shapes::creature_with_vertices(1500, 0.0);
        let n = s.mesh.vertex_count();
        let p = &s.mesh.positions;
        let d = straight_line_distances(&s.mesh);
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
        let half = mirrored_where(&s, |v| p[v][0] < 0.0);
        let votes = patch_votes(&o, &patch, &half);
        let (fixed, _) = repair(&votes, &patch, &half, &s.symmetry);
        let right = in_place(&fixed);
        assert!(right as f64 > 0.9 * n as f64, "{right} of {n} right");
    }

    #[test]
    fn a_broken_symmetry_of_y_is_passed_over_for_xs_but_a_doubled_part_still_takes_ys() {
        let s = shapes::creature_with_vertices(1500, 0.0);
        let n = s.mesh.vertex_count();
        let p = &s.mesh.positions;
        let d = straight_line_distances(&s.mesh);
        let o = Orientation::new(&s.mesh, &s.mesh);
        let patch = patches(&d, n, PATCHES);
        let identity: Vec<u32> = (0..n as u32).collect();
        let right = in_place;
        // Y's symmetry broken on the front (y > 0.3 of the extent): each vertex there left in
        // place, as a search that reflects a part onto itself leaves it.
        let top = p.iter().map(|v| v[1]).fold(f64::MIN, f64::max);
        let broken = mirrored_where(&s, |v| p[v][1] <= 0.3 * top);
        let front = (0..n).filter(|&v| p[v][1] > 0.3 * top).count();
        assert!(front > n / 20, "{front} vertices in the broken part");
        // The wholly mirrored map: Y's broken symmetry leaves the front mirrored, X's mends it.
        let votes = patch_votes(&o, &patch, &s.symmetry);
        let sym = (&broken[..], &s.symmetry[..]);
        let (with_y, _) = repair_mixed(&votes, &patch, &s.symmetry, (&d, n), sym, false);
        let (with_x, _) = repair_mixed(&votes, &patch, &s.symmetry, (&d, n), sym, true);
        assert!(
            right(&with_y) + front / 2 < n,
            "{} of {n} right with Y's",
            right(&with_y)
        );
        assert!(
            right(&with_x) as f64 > 0.98 * n as f64,
            "{} of {n}",
            right(&with_x)
        );
        // One side (x < 0) doubled onto its twin: X's symmetry would leave it in place, so
        // Y's (right there) moves it even where X's is preferred.
        let doubled = mirrored_where(&s, |v| p[v][0] < 0.0);
        let votes = patch_votes(&o, &patch, &doubled);
        let sym = (&s.symmetry[..], &s.symmetry[..]);
        let (fixed, _) = repair_mixed(&votes, &patch, &doubled, (&d, n), sym, true);
        assert!(
            right(&fixed) as f64 > 0.9 * n as f64,
            "{} of {n} right",
            right(&fixed)
        );
        // A right map has no reversed patch and stays as it is.
        let votes = patch_votes(&o, &patch, &identity);
        assert_eq!(
            repair_mixed(&votes, &patch, &identity, (&d, n), sym, true).0,
            identity
        );
    }
}
