//! Local geometry read from D_g: the area of each vertex's geodesic balls at a few radii.
//!
//! On a surface the geodesic ball of radius r around p has area πr²(1 − K(p)r²/12 + …): at small
//! radii its area measures the Gaussian curvature, at larger ones how the shape spreads around p
//! (a fingertip, a nose or the end of a tail cover far less than a πr² disc; a saddle more). It
//! is intrinsic, so an isometry keeps it, and it is *local*, so it tells apart what the global
//! distances of two poses barely do: a map that is a near-isometry at the scale of the limbs but
//! turns the body around (FAUST: the face onto the back of the head, toes onto heels) or sends a
//! leg onto a tail (TOSCA cats, whose poses stretch by 10–15 %, so that the true map distorts the
//! distances as much as such a wrong one).
//!
//! The radii are [`BALL_RADII`] × √area; each area is divided by π r² · area, so a flat disc
//! reads 1 at every radius and shapes of any scale or vertex count compare. Vertex areas come
//! from the mesh when given (barycentric), else each vertex stands for area / n.

use rayon::prelude::*;

use crate::embedding::Embedding;

/// How much the ball areas count in a correspondence (`crate::correspondence` steps 3–4) and
/// a symmetry map ([`crate::symmetry`] steps 2–3).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BallWeights {
    /// Weight of the mean ball-area mismatch ([`BallAreas::mismatch`]) beside the distortion in
    /// the score of a sign pattern or a map.
    pub score: f64,
    /// Weight of the ball areas, divided by √n_Y, as coordinates appended to the eigenbases in
    /// the functional-map refinement's nearest-neighbour step (`crate::refine::refine_map`;
    /// the eigenvectors' entries are of order 1/√n).
    pub coordinates: f64,
}

impl Default for BallWeights {
    /// Chosen on two pairs (BCICP FAUST tr_reg_002 → 003 and TOSCA cat1 → cat5; see
    /// docs/METHOD.md): coordinates 3 / 6 / 10 took them from 0.097 / 0.117 to 0.091 / 0.097,
    /// 0.020 / 0.068, 0.018 / 0.064 mean error.
    fn default() -> Self {
        BallWeights {
            score: 1.0,
            coordinates: 10.0,
        }
    }
}

impl BallWeights {
    /// Ball areas not used: the search and refinement on D_g's distances and spectrum alone.
    pub const OFF: BallWeights = BallWeights {
        score: 0.0,
        coordinates: 0.0,
    };
}

/// The balls' radii, as fractions of √area.
pub const BALL_RADII: [f64; 5] = [0.05, 0.08, 0.12, 0.18, 0.25];

/// Per vertex, the normalised areas of its geodesic balls at [`BALL_RADII`].
#[derive(Debug, Clone, PartialEq)]
pub struct BallAreas {
    /// Row-major n × [`BALL_RADII`].len().
    pub values: Vec<f32>,
}

/// The first of the ascending `radii` above `x` (None: none is, or `x` is NaN), as
/// `radii.iter().position(|&r| x < r)` finds it: most entries of a distance row lie beyond the
/// largest radius and take one comparison, the others a count without branches.
#[inline(always)]
pub(crate) fn first_radius_above<T: PartialOrd + Copy>(x: T, radii: &[T]) -> Option<usize> {
    let (&largest, smaller) = radii.split_last()?;
    // x < largest: x is no NaN, so the first radius above it is the count of those at most x.
    (x < largest).then(|| smaller.iter().filter(|&&r| r <= x).count())
}

impl BallAreas {
    /// The ball areas of every vertex from the distance matrix `d` (n × n, row-major) and the
    /// vertex areas (which sum to the surface's area).
    pub fn new(d: &[f32], n: usize, vertex_areas: &[f64]) -> BallAreas {
        assert_eq!(d.len(), n * n, "the distance matrix is not n × n");
        assert_eq!(vertex_areas.len(), n, "one area per vertex");
        let area: f64 = vertex_areas.iter().sum();
        let r = BALL_RADII.len();
        let radii: Vec<f32> = BALL_RADII
            .iter()
            .map(|f| (f * area.sqrt()) as f32)
            .collect();
        let values = d
            .par_chunks_exact(n)
            .flat_map_iter(|row| {
                // The area within each radius: bin every vertex by the first radius it is within.
                let mut bins = vec![0.0f64; r];
                for (&x, &a) in row.iter().zip(vertex_areas) {
                    if let Some(b) = first_radius_above(x, &radii) {
                        bins[b] += a;
                    }
                }
                let mut within = 0.0;
                (0..r)
                    .map(|b| {
                        within += bins[b];
                        (within / (std::f64::consts::PI * BALL_RADII[b].powi(2) * area)) as f32
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
        BallAreas { values }
    }

    /// The ball areas with every vertex standing for the same area (no mesh at hand).
    pub fn uniform(d: &[f32], n: usize, area: f64) -> BallAreas {
        BallAreas::new(d, n, &vec![area / n.max(1) as f64; n])
    }

    /// The ball areas times `weight` as an embedding (n points, one coordinate per radius): the
    /// extra coordinates of the functional-map refinement (`crate::refine::Extra`).
    pub fn weighted(&self, weight: f64) -> Embedding {
        let k = BALL_RADII.len();
        Embedding {
            n: self.values.len() / k,
            k,
            coords: self.values.iter().map(|&v| weight * v as f64).collect(),
        }
    }

    /// Vertex p's ball areas.
    pub fn of(&self, p: usize) -> &[f32] {
        let r = BALL_RADII.len();
        &self.values[p * r..(p + 1) * r]
    }

    /// How far the map `image` (vertex of self → vertex of `other`) moves vertices' ball areas:
    /// the mean over `vertices` and radii of |B_self(p) − B_other(image(p))|.
    pub fn mismatch(
        &self,
        other: &BallAreas,
        vertices: impl IntoIterator<Item = usize>,
        image: impl Fn(usize) -> usize,
    ) -> f64 {
        let (mut sum, mut count) = (0.0f64, 0usize);
        for p in vertices {
            let (a, b) = (self.of(p), other.of(image(p)));
            sum += a
                .iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() as f64)
                .sum::<f64>();
            count += a.len();
        }
        sum / count.max(1) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::{BALL_RADII, first_radius_above};
    use crate::bulge::BULGE_RADII;

    #[test]
    fn the_first_radius_above_is_what_a_linear_search_finds() {
        // Both modules' radii are ascending, which the count relies on.
        assert!(BALL_RADII.is_sorted() && BULGE_RADII.is_sorted());
        let radii = [0.5f32, 1.0, 1.0, 2.0, 3.5];
        let probes = [
            -1.0,
            0.0,
            0.25,
            0.5,
            0.75,
            1.0,
            1.5,
            2.0,
            3.0,
            3.5,
            4.0,
            f32::INFINITY,
            f32::NAN,
        ];
        for x in probes {
            let want = radii.iter().position(|&r| x < r);
            assert_eq!(first_radius_above(x, &radii), want, "x {x}");
        }
        assert_eq!(first_radius_above(1.0f64, &[]), None);
        // NaN radii (a NaN scale): never above anything, as in the linear search.
        assert_eq!(first_radius_above(1.0f32, &[f32::NAN; 3]), None);
    }
}
