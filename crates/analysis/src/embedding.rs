//! The spectral embedding of a shape: vertex p ↦ (√|λ_j| φ_j(p))_{j<k}, the coordinates in which
//! Euclidean distances approximate the kernel (exactly so for the MDS kernel's positive part).

use isoscope_spectral::Spectrum;

/// Row-major n × k coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Embedding {
    /// Vertices.
    pub n: usize,
    /// Dimensions.
    pub k: usize,
    /// `coords[p * k + j]`.
    pub coords: Vec<f64>,
}

impl Embedding {
    /// The first `k` eigenpairs of `spectrum`, each scaled by √|λ|.
    pub fn from_spectrum(spectrum: &Spectrum, k: usize) -> Embedding {
        let k = k.min(spectrum.k());
        let n = spectrum.n;
        let mut coords = vec![0.0; n * k];
        for j in 0..k {
            let s = spectrum.values[j].abs().sqrt();
            for (p, &x) in spectrum.vector(j).iter().enumerate() {
                coords[p * k + j] = s * x;
            }
        }
        Embedding { n, k, coords }
    }

    /// Coordinates of vertex p.
    pub fn point(&self, p: usize) -> &[f64] {
        &self.coords[p * self.k..(p + 1) * self.k]
    }

    /// The points `ids`, in that order.
    pub fn subset(&self, ids: &[usize]) -> Embedding {
        Embedding {
            n: ids.len(),
            k: self.k,
            coords: ids.iter().flat_map(|&p| self.point(p).to_vec()).collect(),
        }
    }

    /// The embedding with coordinate j multiplied by `signs[j]`.
    pub fn flipped(&self, signs: &[f64]) -> Embedding {
        let mut e = self.clone();
        for p in 0..self.n {
            for j in 0..self.k {
                e.coords[p * self.k + j] *= signs[j];
            }
        }
        e
    }

    /// Each point multiplied by the k × k matrix `c` (row-major) on the right: x ↦ x C.
    pub fn transformed(&self, c: &[f64]) -> Embedding {
        let k = self.k;
        let mut coords = vec![0.0; self.n * k];
        for p in 0..self.n {
            let x = self.point(p);
            for j in 0..k {
                coords[p * k + j] = (0..k).map(|i| x[i] * c[i * k + j]).sum();
            }
        }
        Embedding {
            n: self.n,
            k,
            coords,
        }
    }

    /// The embedding with `extra`'s coordinates (same points) appended to each point's.
    pub fn joined(&self, extra: &Embedding) -> Embedding {
        assert_eq!(self.n, extra.n, "embeddings of different point counts");
        Embedding {
            n: self.n,
            k: self.k + extra.k,
            coords: (0..self.n)
                .flat_map(|p| self.point(p).iter().chain(extra.point(p)).copied())
                .collect(),
        }
    }
}
