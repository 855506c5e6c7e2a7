//! Refinement of a vertex map between two shapes through their eigenbases.

use isoscope_spectral::Spectrum;

use crate::embedding::Embedding;
use crate::nearest::nearest;

/// The first `k` eigenvectors of `spectrum`, unscaled, as an n × k embedding.
fn basis(spectrum: &Spectrum, k: usize) -> Embedding {
    let n = spectrum.n;
    Embedding {
        n,
        k,
        coords: (0..n)
            .flat_map(|p| (0..k).map(move |j| spectrum.vector(j)[p]))
            .collect(),
    }
}

/// Functional-map refinement (as in ZoomOut) of a map from X to Y in the unscaled eigenbases:
/// C = Φ_Xᵀ Φ_Y[s] (the least-squares k × k matrix with Φ_X C ≈ Φ_Y∘s, Φ_X having orthonormal
/// columns), then s(p) = the vertex of Y nearest Φ_X(p) C; `rounds` times for each k from `k0`
/// up to the smaller spectrum's size, in steps of 2. C may rotate within nearly repeated
/// eigenvalues' subspaces, which sign patterns alone cannot.
pub fn refine_map(x: &Spectrum, y: &Spectrum, map: Vec<u32>, k0: usize, rounds: usize) -> Vec<u32> {
    refine_map_to(x, y, map, k0, usize::MAX, rounds)
}

/// [`refine_map`] with the basis growing only up to `k_end` (a cheap look at a hypothesis).
pub fn refine_map_to(
    x: &Spectrum,
    y: &Spectrum,
    mut map: Vec<u32>,
    k0: usize,
    k_end: usize,
    rounds: usize,
) -> Vec<u32> {
    let kmax = x.k().min(y.k()).min(k_end);
    let mut k = k0.min(kmax).max(1);
    loop {
        let bx = basis(x, k);
        let by = basis(y, k);
        for _ in 0..rounds {
            let mut c = vec![0.0f64; k * k];
            for p in 0..x.n {
                let u = bx.point(p);
                let v = by.point(map[p] as usize);
                for i in 0..k {
                    for j in 0..k {
                        c[i * k + j] += u[i] * v[j];
                    }
                }
            }
            map = nearest(&bx.transformed(&c), &by);
        }
        if k >= kmax {
            return map;
        }
        k = (k + 2).min(kmax);
    }
}
