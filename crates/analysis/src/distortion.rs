//! Scores shared by the map searches: sampled vertex pairs, the geodesic distortion of a map,
//! the asymmetry of an eigenvector's value distribution.

/// Deterministic pseudo-random vertex pairs (p ≠ q).
pub fn sample_pairs(n: usize, count: usize) -> Vec<(usize, usize)> {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    (0..count)
        .map(|_| {
            loop {
                let (p, q) = (next(), next());
                if p != q {
                    break (p, q);
                }
            }
        })
        .collect()
}

/// The distinct vertices of `pairs`, ascending (the points a sign pattern is scored on).
pub fn sampled_vertices(pairs: &[(usize, usize)]) -> Vec<usize> {
    let mut v: Vec<usize> = pairs.iter().flat_map(|&(p, q)| [p, q]).collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The `free` eigenvectors allowed to flip: indices 1..k0 by ascending `asym` (ties by index);
/// never the Perron vector, index 0.
pub fn free_eigenvectors(asym: &[f64], free: usize) -> Vec<usize> {
    let k0 = asym.len();
    let mut order: Vec<usize> = (1..k0).collect();
    order.sort_by(|&a, &b| asym[a].total_cmp(&asym[b]).then(a.cmp(&b)));
    order.truncate(free.min(k0.saturating_sub(1)));
    order
}

/// Signs of `k0` eigenvectors: −1 at `free[b]` where bit b of `pattern` is set, +1 elsewhere.
pub fn sign_pattern(k0: usize, free: &[usize], pattern: u32) -> Vec<f64> {
    let mut signs = vec![1.0; k0];
    for (b, &j) in free.iter().enumerate() {
        if pattern & (1 << b) != 0 {
            signs[j] = -1.0;
        }
    }
    signs
}

/// A search's sign patterns grouped by the eigenvectors they keep: for each subset of `free`
/// left out (only the empty one unless `partial`), the weights of the `k0` eigenvectors (0 left
/// out, 1 kept) and the patterns flipping a non-empty subset of the kept free ones (the empty
/// subset is the identity); without `partial`, the order of [`sign_pattern`]'s.
pub fn pattern_groups(k0: usize, free: &[usize], partial: bool) -> Vec<(Vec<f64>, Vec<Vec<f64>>)> {
    let masks = if partial { 1u32 << free.len() } else { 1 };
    (0..masks)
        .map(|mask| {
            let mut keep = vec![1.0; k0];
            let mut live = Vec::new();
            for (b, &j) in free.iter().enumerate() {
                if mask & (1 << b) != 0 {
                    keep[j] = 0.0;
                } else {
                    live.push(j);
                }
            }
            let patterns = (1u32..(1u32 << live.len()))
                .map(|bits| {
                    let mut signs = sign_pattern(k0, &live, bits);
                    signs.iter_mut().zip(&keep).for_each(|(s, w)| *s *= w);
                    signs
                })
                .collect();
            (keep, patterns)
        })
        .collect()
}

/// Asymmetry of a value distribution: W1(φ, −φ) / mean|φ|.
pub fn asymmetry(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let w1: f64 = (0..n).map(|i| (s[i] + s[n - 1 - i]).abs()).sum::<f64>() / n as f64;
    let mean: f64 = v.iter().map(|x| x.abs()).sum::<f64>() / n as f64;
    w1 / mean.max(f64::MIN_POSITIVE)
}

/// mean |D_X(p,q) − D_Y(s(p),s(q))| over `pairs`, relative to mean D_X(p,q): how far the map
/// `s` from X to Y is from an isometry (X = Y for a self-map).
pub fn distortion(
    dx: &[f32],
    nx: usize,
    dy: &[f32],
    ny: usize,
    pairs: &[(usize, usize)],
    s: impl Fn(usize) -> usize,
) -> f64 {
    let (mut err, mut total) = (0.0f64, 0.0f64);
    for &(p, q) in pairs {
        let a = dx[p * nx + q] as f64;
        let b = dy[s(p) * ny + s(q)] as f64;
        err += (a - b).abs();
        total += a;
    }
    err / total.max(f64::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pattern_groups_cover_every_nonidentity_pattern_once() {
        let free = [3, 1, 2];
        let plain = pattern_groups(4, &free, false);
        assert_eq!(plain.len(), 1);
        let expected: Vec<Vec<f64>> = (1..8).map(|b| sign_pattern(4, &free, b)).collect();
        assert_eq!(plain[0].1, expected);
        // Partial: every pattern in {+1, −1, 0}^3 with at least one −1, exactly once.
        let mut all: Vec<Vec<f64>> = Vec::new();
        for (keep, patterns) in pattern_groups(4, &free, true) {
            for signs in patterns {
                assert_eq!(signs[0], 1.0);
                for j in 0..4 {
                    assert_eq!(signs[j].abs(), keep[j]);
                }
                assert!(signs.contains(&-1.0));
                all.push(signs);
            }
        }
        assert_eq!(all.len(), 27 - 8);
        all.sort_by(|a, b| a.partial_cmp(b).unwrap());
        all.dedup();
        assert_eq!(all.len(), 19);
    }
}
