//! The correspondence's last step: ZoomOut (Melzi et al. 2019) in the two meshes'
//! Laplace–Beltrami eigenbases, from the map the steps before found.
//!
//! Every step before is driven by D_g, and where two poses are not quite isometric (TOSCA's
//! cats: their legs and neck stretch from pose to pose) the map that distorts D_g least slides
//! along the limbs and crowds parts of X onto part of their image: it distorts D_g *less* than
//! the truth. The Laplace–Beltrami eigenfunctions of a stretched part stretch with it, so a
//! map that carries X's low eigenfunctions onto Y's — what ZoomOut converges to — follows the
//! truth where the distances cannot. The D_g map gives ZoomOut what it cannot find alone: the
//! right basin, orientation included (ZoomOut from a WKS functional map, pyFM's pipeline,
//! mirrors a third of the maps).
//!
//! From the map π, for k = `k0`, `k0` + `step`, …, `k_end`:
//! 1. C (k × k) = the M_X-weighted least-squares fit of Φ_Y∘π by Φ_X, the functional map
//!    Φ_Xᵀ M_X Φ_Y\[π\] (on a sample of X's vertices, below);
//! 2. π(p) = the vertex q of Y whose Φ_Y(q) Cᵀ is nearest Φ_X(p).
//!
//! The steps before the last map only a sample of X's vertices (every (n / `sample`)-th) and
//! fit C to it; the last maps every vertex.

use faer::Mat;
use isoscope_spectral::LaplaceBeltrami;

use crate::embedding::Embedding;
use crate::least_squares::least_squares;
use crate::nearest::nearest_dense;

/// Settings of [`zoomout`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZoomOutOptions {
    /// The basis size the first functional map is fitted in (0: no ZoomOut). 15: the tuning
    /// half with pyFM's ZoomOut from this crate's maps, k0 = 10 / 15 / 20 / 30 — FAUST 96 pairs
    /// 0.0380 → 0.0582 / 0.0301 / 0.0301 / 0.0303, TOSCA cat + horse 83 pairs 0.0412 → 0.0343 /
    /// 0.0367 / 0.0370 (from 10 a human's low eigenfunctions cannot tell left from right).
    pub k0: usize,
    /// The last basis size (the Laplace–Beltrami eigenpairs computed per shape). 100: on the
    /// tuning half, when ZoomOut came, 80 / 100 / 120 / 150 gave TOSCA 0.0374 / 0.0363 / 0.0359 /
    /// 0.0358 and FAUST 0.0321 / 0.0311 / 0.0302 / 0.0300, and 120 was taken; with every later
    /// step in place, 120 / 100 give TOSCA 83 pairs 0.0309 / 0.0312, FAUST 32 pairs 0.0190 /
    /// 0.0191 and the 96 FAUST tuning pairs 0.0239 / 0.0241 (no flips), for about a quarter less
    /// of each basis's time and of the iterations'.
    pub k_end: usize,
    /// Growth of the basis per iteration.
    pub step: usize,
    /// Vertices of X mapped in the iterations before the last (0: every vertex).
    pub sample: usize,
    /// ZoomOut's map sharpened by the correspondence's local refinement once more: ZoomOut maps
    /// each vertex to the nearest image of Y's basis, which follows the stretch of a limb but
    /// not the vertex spacing; distances to near anchors place it on the right vertex nearby
    /// (tuning half, TOSCA cat + horse 83 pairs: 0.0326 → 0.0311 with flips counted).
    pub sharpen: bool,
}

impl Default for ZoomOutOptions {
    fn default() -> Self {
        ZoomOutOptions {
            k0: 15,
            k_end: 100,
            step: 5,
            sample: 1000,
            sharpen: true,
        }
    }
}

impl ZoomOutOptions {
    /// Whether the step runs.
    pub fn enabled(&self) -> bool {
        self.k0 > 0 && self.k_end > 0
    }

    /// The Laplace–Beltrami eigenpairs the step computes for a mesh of `n` vertices (what a
    /// cache of the bases must hold).
    pub fn basis_size(&self, n: usize) -> usize {
        self.k_end.min(n)
    }
}

/// The first `k` columns of an n × K column-major basis as a faer matrix.
fn columns(basis: &LaplaceBeltrami, k: usize) -> Mat<f64> {
    Mat::from_fn(basis.n(), k, |p, j| basis.vector(j)[p])
}

/// The rows `ids` of `m` as an embedding (row-major).
fn rows_of(m: faer::MatRef<'_, f64>, ids: Option<&[usize]>) -> Embedding {
    let k = m.ncols();
    let coords: Vec<f64> = match ids {
        Some(ids) => ids
            .iter()
            .flat_map(|&p| (0..k).map(move |j| m[(p, j)]))
            .collect(),
        None => (0..m.nrows())
            .flat_map(|p| (0..k).map(move |j| m[(p, j)]))
            .collect(),
    };
    Embedding {
        n: ids.map_or(m.nrows(), <[usize]>::len),
        k,
        coords,
    }
}

/// ZoomOut of `map` (X → Y) from `x`'s basis to `y`'s (module doc); the bases need at least
/// `k_end` eigenpairs (fewer: the step stops at the smaller size).
pub fn zoomout(
    x: &LaplaceBeltrami,
    y: &LaplaceBeltrami,
    mut map: Vec<u32>,
    options: ZoomOutOptions,
) -> Vec<u32> {
    assert_eq!(map.len(), x.n(), "the map does not cover X");
    let k_end = options.k_end.min(x.k()).min(y.k());
    if !options.enabled() || k_end == 0 {
        return map;
    }
    let (phi_x, phi_y) = (columns(x, k_end), columns(y, k_end));
    let sample: Option<Vec<usize>> =
        (options.sample > 0 && x.n() > 2 * options.sample).then(|| {
            (0..options.sample)
                .map(|i| i * x.n() / options.sample)
                .collect()
        });
    let fit_on: Vec<usize> = sample.clone().unwrap_or_else(|| (0..x.n()).collect());
    let mut k = options.k0.min(k_end).max(1);
    loop {
        let last = k >= k_end;
        let c = fitted(&phi_x, &x.mass, &phi_y, &map, &fit_on, k);
        // Y's vertices carried into X's basis, q ↦ Φ_Y(q) Cᵀ.
        let targets = phi_y.subcols(0, k) * c.transpose();
        let targets = rows_of(targets.as_ref(), None);
        let queries = phi_x.subcols(0, k);
        match sample.as_deref().filter(|_| !last) {
            Some(s) => {
                let images = nearest_dense(&rows_of(queries, Some(s)), &targets);
                s.iter().zip(images).for_each(|(&p, q)| map[p] = q);
            }
            None => map = nearest_dense(&rows_of(queries, None), &targets),
        }
        if last {
            return map;
        }
        k = (k + options.step.max(1)).min(k_end);
    }
}

/// C (k × k) minimising Σ_{p ∈ S} M_p |Φ_X(p) C − Φ_Y(π(p))|² over the vertices S of `on`.
fn fitted(
    phi_x: &Mat<f64>,
    mass: &[f64],
    phi_y: &Mat<f64>,
    map: &[u32],
    on: &[usize],
    k: usize,
) -> Mat<f64> {
    let a = Mat::<f64>::from_fn(on.len(), k, |r, j| phi_x[(on[r], j)]);
    let b = Mat::<f64>::from_fn(on.len(), k, |r, j| phi_y[(map[on[r]] as usize, j)]);
    let weights: Vec<f64> = on.iter().map(|&p| mass[p]).collect();
    least_squares(&a, &b, Some(&weights))
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::TriMesh;
    use isoscope_mesh::shapes::creature;
    use isoscope_spectral::laplace_beltrami;

    /// Mean straight-line distance between each vertex's image and its true image.
    fn error(mesh: &TriMesh, map: &[u32], truth: impl Fn(usize) -> usize) -> f64 {
        let d = |a: usize, b: usize| {
            let (p, q) = (mesh.positions[a], mesh.positions[b]);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        (0..map.len())
            .map(|p| d(map[p] as usize, truth(p)))
            .sum::<f64>()
            / map.len() as f64
    }

    #[test]
    fn a_noisy_map_of_a_shape_onto_itself_comes_back_to_the_identity() {
        let shape = creature(20, 0.0);
        let mesh = &shape.mesh;
        let n = mesh.vertex_count();
        let lb = laplace_beltrami(mesh, 40, 1e-10).unwrap();
        // Every fifth vertex sent to another vertex nearby (a neighbour of a neighbour).
        let topology = isoscope_mesh::Topology::build(mesh);
        let mut noisy: Vec<u32> = (0..n as u32).collect();
        for p in (0..n).step_by(5) {
            let ring = topology.vertex_vertices.row(p);
            let q = ring[p % ring.len()] as usize;
            let ring2 = topology.vertex_vertices.row(q);
            noisy[p] = ring2[(p / 5) % ring2.len()];
        }
        let before = error(mesh, &noisy, |p| p);
        let options = ZoomOutOptions {
            k0: 10,
            k_end: 40,
            step: 5,
            sample: 0,
            sharpen: false,
        };
        let after = error(mesh, &zoomout(&lb, &lb, noisy, options), |p| p);
        assert!(
            after < 0.25 * before,
            "mean error {before:.4} → {after:.4}: ZoomOut did not clean the map up"
        );
    }

    #[test]
    fn zoomout_keeps_a_mirror_image_mirrored_and_off_does_nothing() {
        let shape = creature(20, 0.0);
        let mesh = &shape.mesh;
        let lb = laplace_beltrami(mesh, 30, 1e-10).unwrap();
        let mirror = shape.symmetry.clone();
        let options = ZoomOutOptions {
            k0: 10,
            k_end: 30,
            step: 5,
            sample: 0,
            sharpen: false,
        };
        let kept = zoomout(&lb, &lb, mirror.clone(), options);
        let sym = |p: usize| mirror[p] as usize;
        assert!(
            error(mesh, &kept, sym) < 0.2 * error(mesh, &kept, |p| p),
            "ZoomOut left the mirror image's basin"
        );
        let off = ZoomOutOptions { k0: 0, ..options };
        assert_eq!(zoomout(&lb, &lb, mirror.clone(), off), mirror);
    }
}
