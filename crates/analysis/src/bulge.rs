//! Local extrinsic shape: how far each vertex stands out of its geodesic neighbourhood, at a
//! few scales — what tells a body facing forward from one turned around.
//!
//! A human body has a near-isometric half-turn about its long axis (limbs onto their twins, the
//! front onto the back) that keeps the orientation, so neither D_g nor the orientation test
//! tells a map from the same map turned around ([`crate::turn`]). What the turn does not keep is
//! the local *extrinsic* shape of the parts that articulation leaves rigid: the nose against
//! the back of the head, toes against heels, kneecaps against the hollows of the knees. The
//! bulge of vertex p at radius r is h_r(p) = (p − c_r(p)) · n(p) / r, with c_r(p) the
//! area-weighted centroid of the vertices within geodesic distance r of p and n(p) the outward
//! vertex normal: positive where the surface is convex around p (a fingertip, a nose), negative
//! where it is hollow, near 0 where it is flat at that scale. The radii are [`BULGE_RADII`] ×
//! √area, so that the value does not depend on the shape's scale or vertex count.

use rayon::prelude::*;

use isoscope_mesh::TriMesh;
use isoscope_mesh::trimesh::{dot, sub};

use crate::ball_area::first_radius_above;
use crate::orientation::outward_normals;

/// The bulges' radii, as fractions of √area.
pub const BULGE_RADII: [f64; 3] = [0.05, 0.1, 0.2];

/// Per vertex, its bulges at [`BULGE_RADII`] (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Bulges {
    /// Row-major n × [`BULGE_RADII`].len().
    values: Vec<f32>,
}

impl Bulges {
    /// The bulges of every vertex of `mesh` from its distance matrix `d` (n × n, row-major) and
    /// its vertex areas (which sum to the surface's area).
    pub fn new(mesh: &TriMesh, d: &[f32], vertex_areas: &[f64]) -> Bulges {
        let n = mesh.vertex_count();
        assert_eq!(d.len(), n * n, "the distance matrix is not n × n");
        assert_eq!(vertex_areas.len(), n, "one area per vertex");
        let normals = outward_normals(mesh);
        let area: f64 = vertex_areas.iter().sum();
        let radii: Vec<f64> = BULGE_RADII.iter().map(|f| f * area.sqrt()).collect();
        let r = radii.len();
        let values = d
            .par_chunks_exact(n)
            .enumerate()
            .flat_map_iter(|(p, row)| {
                // Area and area-weighted position of the vertices within each radius: every
                // vertex binned by the first radius it is within, then summed outwards.
                let mut bins = vec![(0.0f64, [0.0f64; 3]); r];
                for (q, (&x, &a)) in row.iter().zip(vertex_areas).enumerate() {
                    if let Some(b) = first_radius_above(x as f64, &radii) {
                        let at = mesh.positions[q];
                        bins[b].0 += a;
                        (0..3).for_each(|k| bins[b].1[k] += a * at[k]);
                    }
                }
                let (mut weight, mut moment) = (0.0f64, [0.0f64; 3]);
                let (at, normal) = (mesh.positions[p], normals[p]);
                (0..r)
                    .map(|b| {
                        weight += bins[b].0;
                        (0..3).for_each(|k| moment[k] += bins[b].1[k]);
                        if weight <= 0.0 {
                            return 0.0;
                        }
                        let centre = moment.map(|m| m / weight);
                        (dot(sub(at, centre), normal) / radii[b]) as f32
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        Bulges { values }
    }

    /// Vertex p's bulges.
    pub fn of(&self, p: usize) -> &[f32] {
        let r = BULGE_RADII.len();
        &self.values[p * r..(p + 1) * r]
    }

    /// How far the map (vertex p of self → vertex `map[p]` of `other`) moves the vertices'
    /// bulges: the mean over p of Σ_r |h_r(p) − h_r(map[p])|.
    pub fn mismatch(&self, other: &Bulges, map: &[u32]) -> f64 {
        let sum: f64 = map
            .par_iter()
            .enumerate()
            .map(|(p, &q)| {
                self.of(p)
                    .iter()
                    .zip(other.of(q as usize))
                    .map(|(a, b)| (a - b).abs() as f64)
                    .sum::<f64>()
            })
            .sum();
        sum / map.len().max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::VertexAreaKind;
    use isoscope_mesh::shapes;

    /// All-pairs Euclidean distances: on a sphere the geodesic balls are the Euclidean ones
    /// (radius-monotone), which is all the bulges need.
    fn chords(mesh: &TriMesh) -> Vec<f32> {
        let n = mesh.vertex_count();
        let mut d = vec![0.0f32; n * n];
        for p in 0..n {
            for q in 0..n {
                let e = sub(mesh.positions[p], mesh.positions[q]);
                d[p * n + q] = dot(e, e).sqrt() as f32;
            }
        }
        d
    }

    /// `mesh`'s chord distances, barycentric vertex areas and the bulges from them.
    fn bulges_of(mesh: &TriMesh) -> (Vec<f32>, Vec<f64>, Bulges) {
        let d = chords(mesh);
        let areas = mesh.vertex_areas(VertexAreaKind::Barycentric);
        let bulges = Bulges::new(mesh, &d, &areas);
        (d, areas, bulges)
    }

    #[test]
    fn a_sphere_bulges_alike_everywhere_and_outward_whichever_way_it_is_wound() {
        let s = shapes::icosphere(1.0, 16);
        let mesh = &s.mesh;
        let (d, areas, bulges) = bulges_of(mesh);
        // On a sphere of radius R the cap of chord radius r is r²/(2R) high and, its area spread
        // evenly over its height, has its centroid half as deep: h_r = r/(4R).
        let area: f64 = areas.iter().sum();
        let radius = (area / (4.0 * std::f64::consts::PI)).sqrt();
        for (b, f) in BULGE_RADII.iter().enumerate() {
            let r = f * area.sqrt();
            let expected = r / (4.0 * radius);
            for p in 0..mesh.vertex_count() {
                let h = bulges.of(p)[b] as f64;
                assert!(
                    (h - expected).abs() < 0.25 * expected,
                    "vertex {p} radius {f}: {h} against {expected}"
                );
            }
        }
        // Wound inward, the normals are turned round: the same bulges.
        let inward = TriMesh::new(
            mesh.positions.clone(),
            mesh.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
        );
        let again = Bulges::new(&inward, &d, &areas);
        let identity: Vec<u32> = (0..mesh.vertex_count() as u32).collect();
        assert!(bulges.mismatch(&again, &identity) < 1e-6);
    }

    #[test]
    fn the_creatures_mirror_keeps_its_bulges_and_a_collapse_does_not() {
        let s = shapes::creature_with_vertices(1500, 0.0);
        let (_, _, bulges) = bulges_of(&s.mesh);
        let n = s.mesh.vertex_count();
        let identity: Vec<u32> = (0..n as u32).collect();
        assert_eq!(bulges.mismatch(&bulges, &identity), 0.0);
        // Its left/right mirror is an isometry that keeps every bulge; a map onto one vertex
        // moves them.
        let mirrored = bulges.mismatch(&bulges, &s.symmetry);
        let collapsed = bulges.mismatch(&bulges, &vec![0; n]);
        assert!(
            mirrored < 0.1 * collapsed,
            "mirror {mirrored} against collapse {collapsed}"
        );
    }
}
