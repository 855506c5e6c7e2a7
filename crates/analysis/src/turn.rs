//! A body turned around: the map that sends each limb onto its twin *and* the front onto the
//! back. It is a rotation of the shape, so it keeps the orientation (the mirror repair cannot see
//! it), and between two poses of different people it distorts D_g about as little as the truth.
//! The search finds such maps more easily than the truth; given Y's own turn t_Y — its best
//! self-map other than the identity that keeps the orientation ([`crate::symmetry`]'s search with
//! the preference reversed) — each finalist π of the correspondence has its turned twin t_Y∘π,
//! scored beside it.

use crate::mirror::MIN_DISTINCT;
use crate::symmetry::{MAX_STILL_FRACTION, SymmetryMap, distinct_fraction};

/// A turn found for Y is used only if it distorts D_g at most this much (relative to the mean
/// distance): a quadruped's head-to-tail turn distorts far more and is never a candidate.
pub const MAX_TURN_DISTORTION: f64 = 0.15;

/// Whether a self-map found by the turn search is one: it keeps the orientation (`keeps`: the
/// search falls back to a reflection where no map keeps it), distorts at most
/// [`MAX_TURN_DISTORTION`], hits at least [`MIN_DISTINCT`] of the vertices and leaves at most
/// [`MAX_STILL_FRACTION`] of them (`still`) in place (a rotation about an axis moves all but
/// the axis; on the tuning half a map collapsed towards the identity was found instead for some
/// shapes, which only re-sharpens the map).
pub fn plausible(turn: &SymmetryMap, keeps: bool, still: f64) -> bool {
    keeps
        && turn.distortion <= MAX_TURN_DISTORTION
        && distinct_fraction(&turn.map) >= MIN_DISTINCT
        && still <= MAX_STILL_FRACTION
}

/// t_Y∘π: `map` followed by Y's turn.
pub fn turned(map: &[u32], turn_y: &[u32]) -> Vec<u32> {
    map.iter().map(|&q| turn_y[q as usize]).collect()
}

#[cfg(test)]
mod tests {
    use super::{plausible, turned};
    use crate::control::Unattended;
    use crate::orientation::Orientation;
    use crate::refine::SearchOptions;
    use crate::symmetry::{mirror_and_turn_checked, still_share, symmetry_checked, turn_checked};
    use isoscope_geodesic::{FimOptions, FimSolver};
    use isoscope_mesh::{Topology, TriMesh, shapes};
    use isoscope_spectral::{DistanceOperator, Kernel, top_k};

    /// The vertex of `mesh` nearest each vertex's image under `f` (an exact map by positions).
    fn by_positions(mesh: &TriMesh, f: impl Fn([f64; 3]) -> [f64; 3]) -> Vec<u32> {
        let p = &mesh.positions;
        p.iter()
            .map(|&v| {
                let w = f(v);
                let d2 = |q: &[f64; 3]| (0..3).map(|i| (q[i] - w[i]).powi(2)).sum::<f64>();
                (0..p.len())
                    .min_by(|&a, &b| d2(&p[a]).total_cmp(&d2(&p[b])))
                    .unwrap() as u32
            })
            .collect()
    }

    #[test]
    fn an_ellipsoids_turn_is_one_of_its_half_turns_and_keeps_the_orientation() {
        // Three distinct axes: the symmetries are three reflections and three half-turns about
        // the axes (and the point reflection); the turn search must find a half-turn, the
        // symmetry search a reflection.
        let sphere = shapes::icosphere(1.0, 15);
        let positions = sphere
            .mesh
            .positions
            .iter()
            .map(|p| [p[0] * 1.3, p[1] * 0.9, p[2] * 0.6])
            .collect();
        let mesh = TriMesh::new(positions, sphere.mesh.triangles.clone());
        let n = mesh.vertex_count();
        let topology = Topology::build(&mesh);
        let fim = FimSolver::new(&mesh, &topology, FimOptions::default());
        let d = fim.all_pairs(&|_| {}).unwrap();
        let d = d.as_slice();
        let spectrum = top_k(
            &DistanceOperator::new(d, n, Kernel::Raw).unwrap(),
            20,
            1e-10,
        )
        .unwrap();
        let error = |a: &[u32], b: &[u32]| {
            let sum: f64 = (0..n)
                .map(|p| d[a[p] as usize * n + b[p] as usize] as f64)
                .sum();
            sum / n as f64 / mesh.total_area().sqrt()
        };
        let half_turns = [
            by_positions(&mesh, |[x, y, z]| [x, -y, -z]),
            by_positions(&mesh, |[x, y, z]| [-x, y, -z]),
            by_positions(&mesh, |[x, y, z]| [-x, -y, z]),
        ];
        let reflections = [
            by_positions(&mesh, |[x, y, z]| [-x, y, z]),
            by_positions(&mesh, |[x, y, z]| [x, -y, z]),
            by_positions(&mesh, |[x, y, z]| [x, y, -z]),
        ];
        let nearest = |m: &[u32], exact: &[Vec<u32>]| {
            exact
                .iter()
                .map(|e| error(m, e))
                .fold(f64::INFINITY, f64::min)
        };
        let orientation = Orientation::new(&mesh, &mesh);
        // The same search, preferring maps that keep the orientation or reverse it.
        let search = |turn: bool| {
            let f = if turn { turn_checked } else { symmetry_checked };
            f(
                d,
                &spectrum,
                Some(&mesh),
                SearchOptions::for_turn(),
                &Unattended,
            )
            .unwrap()
        };
        let turn = search(true);
        let keeps = !orientation.reverses(&turn.map);
        eprintln!(
            "turn: distortion {:.4}, off the nearest half-turn {:.4}, keeps {keeps}",
            turn.distortion,
            nearest(&turn.map, &half_turns)
        );
        assert!(keeps, "a half-turn keeps the orientation");
        assert!(plausible(&turn, keeps, still_share(d, n, &turn.map)));
        assert!(nearest(&turn.map, &half_turns) < 0.02);
        let mirror = search(false);
        eprintln!(
            "mirror: distortion {:.6}, reverses {}, off the nearest reflection {:.4}, half-turn {:.4}",
            mirror.distortion,
            orientation.reverses(&mirror.map),
            nearest(&mirror.map, &reflections),
            nearest(&mirror.map, &half_turns)
        );
        assert!(orientation.reverses(&mirror.map));
        assert!(nearest(&mirror.map, &reflections) < 0.02);
        // A map composed with a half-turn, turned again, is back where it was.
        let identity: Vec<u32> = (0..n as u32).collect();
        let twice = turned(&turned(&identity, &half_turns[0]), &half_turns[0]);
        assert!(error(&twice, &identity) < 0.01);
        // The two searches run as one give the maps each gives alone.
        let (both_mirror, both_turn) =
            mirror_and_turn_checked(d, &spectrum, Some(&mesh), Default::default(), &Unattended)
                .unwrap();
        let alone_mirror = symmetry_checked(
            d,
            &spectrum,
            Some(&mesh),
            SearchOptions::for_mirror(),
            &Unattended,
        )
        .unwrap();
        assert_eq!(both_mirror.map, alone_mirror.map);
        assert_eq!(both_mirror.signs, alone_mirror.signs);
        assert_eq!(both_turn.map, turn.map);
        assert_eq!(both_turn.distortion, turn.distortion);
    }
}
