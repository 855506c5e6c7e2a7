//! Carrying a map found on decimations of two meshes up to the meshes themselves, in O(m·n)
//! memory instead of n².
//!
//! Above a size ([`MultiresolutionOptions::above`]) an analysis runs on a decimation of each
//! shape (its vertices a subset of the mesh's), which gives a coarse map x → y. The full map
//! X → Y starts as that map *carried up*: every vertex of X takes the coarse image of the
//! decimation vertex nearest it (by edge paths), as a vertex of Y. It is then refined as
//! [`crate::local_refine`] refines at one resolution, with distance *rows* instead of matrices:
//!
//! 1. anchors a_1 … a_m: decimation vertices of X spread by farthest points (so vertices of X),
//!    and their images b_i = π(a_i) (vertices of Y); one fast march from each on the full
//!    meshes gives D_X(a_i, ·) and D_Y(b_i, ·) (m × n each);
//! 2. every vertex p of X moves to the vertex q among the `candidates` nearest its current
//!    image on Y (by edge paths) minimising Σ_i |D_X(p, a_i) − c·D_Y(q, b_i)| over the
//!    `nearest` anchors of p (c = the ratio of the two rows' means, as c = mean D_X / mean D_Y
//!    at one resolution); rounds repeat for the vertices that moved until none does;
//! 3. a second pass ([`LiftOptions::passes`]) re-reads the anchors' images under the refined
//!    map, marches from the ones that moved and refines again.
//!
//! The anchors' distances are what an isometry keeps, and near anchors are the ones a
//! near-isometry keeps best; their resolution is the full mesh's, so the map is no longer
//! limited to the decimation's vertex spacing.

use rayon::prelude::*;

use crate::error::AnalysisError;

/// Settings of the refinement of a carried-up map ([`refine_by_rows`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiftOptions {
    /// Anchors (decimation vertices of X by farthest points), each one fast march per shape and
    /// pass.
    pub anchors: usize,
    /// How many of them, the nearest to each vertex, score its candidate images.
    pub nearest: usize,
    /// Candidate images of a vertex: this many vertices of Y nearest its current image.
    pub candidates: usize,
    /// Rounds per pass at most.
    pub rounds: usize,
    /// Passes (each after the first re-reads the anchors' images and marches from them again).
    pub passes: usize,
}

impl Default for LiftOptions {
    fn default() -> Self {
        LiftOptions {
            anchors: 512,
            nearest: 32,
            candidates: 200,
            rounds: 30,
            passes: 1,
        }
    }
}

/// When and how an analysis runs on decimations of its shapes and lifts the result.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MultiresolutionOptions {
    /// Shapes with more vertices than this are decimated for the analysis (0: never).
    pub above: usize,
    /// Vertices of each decimation.
    pub vertices: usize,
    /// The refinement at full resolution.
    pub lift: LiftOptions,
}

impl Default for MultiresolutionOptions {
    fn default() -> Self {
        MultiresolutionOptions {
            above: 6000,
            vertices: 5000,
            lift: LiftOptions::default(),
        }
    }
}

impl MultiresolutionOptions {
    /// Whether a shape of `n` vertices is analysed on a decimation.
    pub fn decimates(&self, n: usize) -> bool {
        self.above > 0 && n > self.above && self.vertices < n
    }
}

/// A refined full-resolution map and what the refinement saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Lifted {
    /// `map[p]`: the vertex of Y matched to vertex p of X.
    pub map: Vec<u32>,
    /// Mean |D_X(a_i, p) − D_Y(b_i, π(p))| over every vertex p and anchor i, relative to the
    /// mean of D_X(a_i, p): the map's distortion as the anchor rows see it.
    pub distortion: f64,
    /// Vertices moved by each round.
    pub moved: Vec<usize>,
}

/// The mean of the entries.
fn mean(v: &[f32]) -> f64 {
    v.par_iter().map(|&x| x as f64).sum::<f64>() / v.len().max(1) as f64
}

/// `map` (X → Y) refined by distances to anchors (module doc, step 2): `x_rows` are D_X(a_i, ·)
/// (m × n_X, row-major), `y_rows` D_Y(b_i, ·) (m × n_Y) for the anchors' images b_i, `around`
/// each vertex of Y's candidate images (n_Y × c, [`crate::neighbourhood::nearest_vertices`]).
pub fn refine_by_rows(
    (x_rows, nx): (&[f32], usize),
    (y_rows, ny): (Vec<f32>, usize),
    around: &[u32],
    mut map: Vec<u32>,
    options: &LiftOptions,
) -> Result<Lifted, AnalysisError> {
    let m = x_rows.len().checked_div(nx).unwrap_or(0);
    if m == 0 || x_rows.len() != m * nx || y_rows.len() != m * ny {
        return Err(AnalysisError::Input(format!(
            "anchor rows of {} and {} entries for {nx} and {ny} vertices",
            x_rows.len(),
            y_rows.len()
        )));
    }
    if map.len() != nx {
        return Err(AnalysisError::Input(format!(
            "a map of {} vertices for X of {nx}",
            map.len()
        )));
    }
    crate::error::check_ids("the map", &map, ny)?;
    let c = around.len().checked_div(ny).unwrap_or(0);
    if c == 0 || around.len() != c * ny {
        return Err(AnalysisError::Input(format!(
            "{} candidate entries for {ny} vertices of Y",
            around.len()
        )));
    }
    crate::error::check_ids("the candidates", around, ny)?;
    let k = options.nearest.clamp(1, m);
    let scale = (mean(x_rows) / mean(&y_rows).max(f64::MIN_POSITIVE)) as f32;
    // Each vertex of X: its k nearest anchors and its distances to them.
    let mut near = vec![0u32; nx * k];
    let mut own = vec![0f32; nx * k];
    near.par_chunks_mut(k)
        .zip(own.par_chunks_mut(k))
        .enumerate()
        .for_each(|(p, (ids, vals))| {
            let mut col: Vec<(f32, u32)> = (0..m).map(|i| (x_rows[i * nx + p], i as u32)).collect();
            let cmp = |a: &(f32, u32), b: &(f32, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
            if k < m {
                col.select_nth_unstable_by(k, cmp);
            }
            for (j, &(v, i)) in col[..k].iter().enumerate() {
                ids[j] = i;
                vals[j] = v;
            }
        });
    // Y's rows by vertex (n_Y × m) and scaled to X's, so a candidate's values lie together.
    let mut yt = vec![0f32; ny * m];
    const BLOCK: usize = 64;
    yt.par_chunks_mut(BLOCK * m)
        .enumerate()
        .for_each(|(b, out)| {
            let q0 = b * BLOCK;
            let rows = out.len() / m;
            for i in 0..m {
                let src = &y_rows[i * ny + q0..i * ny + q0 + rows];
                for (r, &v) in src.iter().enumerate() {
                    out[r * m + i] = scale * v;
                }
            }
        });
    drop(y_rows);
    let mut due = vec![true; nx];
    let mut moved_per_round = Vec::new();
    for round in 0..options.rounds {
        let next: Vec<u32> = (0..nx)
            .into_par_iter()
            .map(|p| {
                if !due[p] {
                    return map[p];
                }
                let ids = &near[p * k..(p + 1) * k];
                let vals = &own[p * k..(p + 1) * k];
                let centre = map[p] as usize;
                let mut best = (f32::INFINITY, map[p]);
                for &q in &around[centre * c..(centre + 1) * c] {
                    let theirs = &yt[q as usize * m..(q as usize + 1) * m];
                    let cost: f32 = ids
                        .iter()
                        .zip(vals)
                        .map(|(&i, &v)| (v - theirs[i as usize]).abs())
                        .sum();
                    if cost < best.0 {
                        best = (cost, q);
                    }
                }
                best.1
            })
            .collect();
        due = next.iter().zip(&map).map(|(a, b)| a != b).collect();
        let moved = due.iter().filter(|&&d| d).count();
        tracing::debug!(round, moved, "lift round");
        moved_per_round.push(moved);
        map = next;
        if moved == 0 {
            break;
        }
    }
    // The distortion on every vertex and anchor (the rows hold D_Y(b_i, π(p)) for every p).
    let (diff, total) = (0..nx)
        .into_par_iter()
        .map(|p| {
            let theirs = &yt[map[p] as usize * m..(map[p] as usize + 1) * m];
            (0..m).fold((0.0f64, 0.0f64), |(d, t), i| {
                let x = x_rows[i * nx + p];
                (d + (x - theirs[i] / scale).abs() as f64, t + x as f64)
            })
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
    Ok(Lifted {
        map,
        distortion: diff / total.max(f64::MIN_POSITIVE),
        moved: moved_per_round,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbourhood::nearest_vertices;
    use isoscope_mesh::Topology;
    use isoscope_mesh::shapes::plane;

    /// Exact distances on a flat patch (geodesic = Euclidean) from `sources`, row per source.
    fn rows(mesh: &isoscope_mesh::TriMesh, sources: &[u32]) -> Vec<f32> {
        sources
            .iter()
            .flat_map(|&s| {
                let a = mesh.positions[s as usize];
                mesh.positions.iter().map(move |b| {
                    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
                        as f32
                })
            })
            .collect()
    }

    #[test]
    fn a_scrambled_identity_comes_back_from_anchor_rows() {
        let mesh = plane(1.0, 30).mesh;
        let topo = Topology::build(&mesh);
        let n = mesh.vertex_count();
        let around = nearest_vertices(&mesh, &topo, 40);
        // Anchors every 37th vertex; their images are right, every other vertex is off by up
        // to a few rings.
        let anchors: Vec<u32> = (0..n as u32).step_by(37).collect();
        let x = rows(&mesh, &anchors);
        let y = rows(&mesh, &anchors);
        let scrambled: Vec<u32> = (0..n).map(|p| around[p * 40 + (p * 7919) % 12]).collect();
        assert!(
            scrambled
                .iter()
                .enumerate()
                .filter(|(p, q)| *p != **q as usize)
                .count()
                > n / 2
        );
        let lifted =
            refine_by_rows((&x, n), (y, n), &around, scrambled, &LiftOptions::default()).unwrap();
        let wrong = lifted
            .map
            .iter()
            .enumerate()
            .filter(|(p, q)| *p != **q as usize)
            .count();
        assert_eq!(wrong, 0, "moved per round {:?}", lifted.moved);
        assert!(lifted.distortion < 1e-6, "{}", lifted.distortion);
    }

    #[test]
    fn rows_of_the_wrong_size_are_an_error() {
        let around = vec![0u32; 4];
        let e = refine_by_rows(
            (&[1.0; 6], 3),
            (vec![1.0; 5], 4),
            &around,
            vec![0; 3],
            &LiftOptions::default(),
        );
        assert!(e.is_err());
    }
}
