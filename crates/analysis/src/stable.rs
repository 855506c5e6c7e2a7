//! Stable regions of two poses under a map π: X → Y (the paper's eq. stable) and a local
//! distortion field from the distance matrices.

use rayon::prelude::*;

/// Stable-region measures.
#[derive(Debug, Clone, PartialEq)]
pub struct StableRegions {
    /// The threshold ε used for the mask.
    pub epsilon: f64,
    /// S_XY: whether each vertex of X is stable (spectral stability ≤ ε).
    pub mask: Vec<bool>,
    /// S̄_XY = Σ_{p∈S} stability(p).
    pub sum: f64,
    /// Share of X's vertices in S_XY.
    pub share: f64,
    /// Per vertex of X: mean |D_X(p,q) − D_Y(π(p),π(q))| / D_X(p,q) over the vertices q within
    /// `radius` of p — how much the neighbourhood of p is stretched (0 where X and Y agree
    /// isometrically, whatever the bending).
    pub local_distortion: Vec<f64>,
}

/// The stable regions of X under `map`, from the spectral `stability` field
/// ([`crate::Correspondence::stability`]) thresholded at `epsilon` (default: its median, so
/// S_XY is the better-matching half), and the local distortion within `radius` of each vertex.
#[allow(clippy::too_many_arguments)]
pub fn stable_regions(
    dx: &[f32],
    nx: usize,
    dy: &[f32],
    ny: usize,
    map: &[u32],
    stability: &[f64],
    epsilon: Option<f64>,
    radius: f64,
) -> StableRegions {
    assert_eq!(map.len(), nx);
    assert_eq!(stability.len(), nx);
    let epsilon = epsilon.unwrap_or_else(|| {
        let mut s = stability.to_vec();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    });
    let mask: Vec<bool> = stability.iter().map(|&s| s <= epsilon).collect();
    let sum = stability
        .iter()
        .zip(&mask)
        .filter(|&(_, &m)| m)
        .map(|(s, _)| s)
        .sum();
    let share = mask.iter().filter(|&&m| m).count() as f64 / nx.max(1) as f64;
    let local_distortion = (0..nx)
        .into_par_iter()
        .map(|p| {
            let row = &dx[p * nx..(p + 1) * nx];
            let yp = map[p] as usize * ny;
            let (mut acc, mut count) = (0.0f64, 0usize);
            for (q, &d) in row.iter().enumerate() {
                let d = d as f64;
                if q != p && d > 0.0 && d <= radius {
                    let e = dy[yp + map[q] as usize] as f64;
                    acc += (d - e).abs() / d;
                    count += 1;
                }
            }
            if count == 0 { 0.0 } else { acc / count as f64 }
        })
        .collect();
    StableRegions {
        epsilon,
        mask,
        sum,
        share,
        local_distortion,
    }
}

/// The spectral stability field of X under a given map (e.g. ground truth), free of eigenvector
/// order and sign: with C = Φ_Xᵀ Φ_Y\[π\] (k × k, the functional map of π), the residual
/// |Φ_X(p) C − Φ_Y(π(p))|₂ scaled by √n_Y (unit mean square eigenvectors) at each vertex of X.
pub fn stability_under_map(
    x: &isoscope_spectral::Spectrum,
    y: &isoscope_spectral::Spectrum,
    map: &[u32],
    k: usize,
) -> Vec<f64> {
    let k = k.min(x.k()).min(y.k());
    let nx = x.n;
    let mut c = vec![0.0f64; k * k];
    for p in 0..nx {
        let q = map[p] as usize;
        for i in 0..k {
            let xi = x.vector(i)[p];
            for j in 0..k {
                c[i * k + j] += xi * y.vector(j)[q];
            }
        }
    }
    let scale = (y.n as f64).sqrt();
    (0..nx)
        .into_par_iter()
        .map(|p| {
            let q = map[p] as usize;
            (0..k)
                .map(|j| {
                    let pred: f64 = (0..k).map(|i| x.vector(i)[p] * c[i * k + j]).sum();
                    let r = (pred - y.vector(j)[q]) * scale;
                    r * r
                })
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_isometric_map_has_no_local_distortion_and_the_mask_follows_epsilon() {
        // Points on a line; Y = X stretched by 2 on the right half.
        let x: Vec<f64> = (0..6).map(|i| i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&v| if v <= 2.0 { v } else { 2.0 + 2.0 * (v - 2.0) })
            .collect();
        let dist = |c: &[f64]| -> Vec<f32> {
            (0..36)
                .map(|i| (c[i / 6] - c[i % 6]).abs() as f32)
                .collect()
        };
        let (dx, dy) = (dist(&x), dist(&x));
        let id: Vec<u32> = (0..6).collect();
        let stab = vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
        let s = stable_regions(&dx, 6, &dy, 6, &id, &stab, Some(0.25), 1.5);
        assert!(s.local_distortion.iter().all(|&d| d == 0.0));
        assert_eq!(s.mask, vec![true, true, true, false, false, false]);
        assert!((s.sum - 0.3).abs() < 1e-12 && (s.share - 0.5).abs() < 1e-12);
        let dy = dist(&y);
        let s = stable_regions(&dx, 6, &dy, 6, &id, &stab, None, 1.5);
        assert_eq!(s.local_distortion[0], 0.0);
        assert!(s.local_distortion[5] > 0.9, "{:?}", s.local_distortion);
        assert_eq!(s.epsilon, 0.3);
    }
}
