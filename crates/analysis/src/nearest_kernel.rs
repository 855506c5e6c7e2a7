//! The dense nearest-neighbour search's fused kernel (AVX2 and FMA): for a block of 16 queries,
//! the product with every target, the target's squared norm added and the least kept per query,
//! all in registers — the scores matrix `crate::nearest::nearest_dense` would otherwise write
//! out and read back is never formed. It finds what the product then the search for the least
//! find, bit for bit: each product summed over the coordinates in order by fused
//! multiply-adds from zero (as the matrix-product kernels sum it), scaled by −2 (exact) and
//! added to the norm (one rounding), the first target of the least score kept.

/// Queries per block: two vectors of 8 lanes.
pub(crate) const QUERIES: usize = 16;

/// Targets scored side by side (each against both query vectors: 8 accumulators).
const TARGETS: usize = 4;

/// Whether this CPU runs [`nearest_block`].
pub(crate) fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// For each of the [`QUERIES`] queries of `block` (coordinate-major: `block[j * QUERIES + i]` is
/// query i's coordinate j, k coordinates), the first index t of the least `norms[t]` −
/// 2 Σ_j `targets[t * k + j]` · q_j (targets row-major, as many as `norms`); 0 where no score
/// is below infinity. Only where [`available`] says so.
pub(crate) fn nearest_block(
    targets: &[f32],
    norms: &[f32],
    k: usize,
    block: &[f32],
) -> [u32; QUERIES] {
    assert!(available(), "the fused kernel needs AVX2 and FMA");
    assert_eq!(targets.len(), norms.len() * k, "k coordinates per target");
    assert_eq!(block.len(), k * QUERIES, "k coordinates per query");
    assert!(norms.len() < 1 << 24, "target indices exact in f32");
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the CPU has AVX2 and FMA (asserted above), the lengths are as the kernel reads
    // them (asserted above).
    return unsafe { nearest_block_avx2(targets, norms, k, block) };
    #[cfg(not(target_arch = "x86_64"))]
    unreachable!("no fused kernel off x86-64")
}

/// [`nearest_block`] in AVX2 and FMA intrinsics.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn nearest_block_avx2(targets: &[f32], norms: &[f32], k: usize, block: &[f32]) -> [u32; QUERIES] {
    use std::arch::x86_64::{
        __m256, _CMP_LT_OQ, _mm256_cmp_ps, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_movemask_ps,
        _mm256_or_ps, _mm256_set1_ps, _mm256_setzero_ps, _mm256_storeu_ps,
    };
    let nt = norms.len();
    let (t, q) = (targets.as_ptr(), block.as_ptr());
    let mut best = [_mm256_set1_ps(f32::INFINITY); 2];
    // The index of each lane's least as an f32 (exact below 2^24: a float select).
    let mut at = [_mm256_setzero_ps(); 2];
    let whole = nt / TARGETS * TARGETS;
    // SAFETY: target u of a group starting at `first` reads targets[(first + u) k + j] for j < k,
    // inside `targets` (nt k long) as first + u < nt; query vector h reads block[j 16 + 8 h ..
    // + 8], inside `block` (16 k long).
    unsafe {
        for first in (0..whole).step_by(TARGETS) {
            let mut acc = [[_mm256_setzero_ps(); 2]; TARGETS];
            for j in 0..k {
                let qs = [
                    _mm256_loadu_ps(q.add(j * QUERIES)),
                    _mm256_loadu_ps(q.add(j * QUERIES + 8)),
                ];
                for (u, acc) in acc.iter_mut().enumerate() {
                    let c = _mm256_set1_ps(*t.add((first + u) * k + j));
                    acc[0] = _mm256_fmadd_ps(c, qs[0], acc[0]);
                    acc[1] = _mm256_fmadd_ps(c, qs[1], acc[1]);
                }
            }
            // The group's scores; only where one of them is below a lane's least (rare once the
            // near targets are found) are they kept one after another, as below.
            let scores: [[__m256; 2]; TARGETS] =
                std::array::from_fn(|u| scored(acc[u], norms[first + u]));
            let mut any = _mm256_setzero_ps();
            for score in &scores {
                for h in 0..2 {
                    any = _mm256_or_ps(any, _mm256_cmp_ps::<_CMP_LT_OQ>(score[h], best[h]));
                }
            }
            if _mm256_movemask_ps(any) != 0 {
                for (u, score) in scores.iter().enumerate() {
                    keep_below(*score, first + u, &mut best, &mut at);
                }
            }
        }
        for target in whole..nt {
            let mut acc = [_mm256_setzero_ps(); 2];
            for j in 0..k {
                let c = _mm256_set1_ps(*t.add(target * k + j));
                acc[0] = _mm256_fmadd_ps(c, _mm256_loadu_ps(q.add(j * QUERIES)), acc[0]);
                acc[1] = _mm256_fmadd_ps(c, _mm256_loadu_ps(q.add(j * QUERIES + 8)), acc[1]);
            }
            keep_below(scored(acc, norms[target]), target, &mut best, &mut at);
        }
    }
    let mut found = [0.0f32; QUERIES];
    // SAFETY: two stores of 8 floats into the 16 of `found`.
    unsafe {
        _mm256_storeu_ps(found.as_mut_ptr(), at[0]);
        _mm256_storeu_ps(found.as_mut_ptr().add(8), at[1]);
    }
    found.map(|i| i as u32)
}

/// One target's products with both query vectors (`acc`) scored against its `norm`: −2 ·
/// product + norm, one rounding (the product by −2 is exact).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn scored(acc: [std::arch::x86_64::__m256; 2], norm: f32) -> [std::arch::x86_64::__m256; 2] {
    use std::arch::x86_64::{_mm256_fmadd_ps, _mm256_set1_ps};
    let norm = _mm256_set1_ps(norm);
    acc.map(|a| _mm256_fmadd_ps(a, _mm256_set1_ps(-2.0), norm))
}

/// One target's scores against both query vectors ([`scored`]) kept, with the target's index,
/// in the lanes where below the least so far.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
fn keep_below(
    score: [std::arch::x86_64::__m256; 2],
    target: usize,
    best: &mut [std::arch::x86_64::__m256; 2],
    at: &mut [std::arch::x86_64::__m256; 2],
) {
    use std::arch::x86_64::{_CMP_LT_OQ, _mm256_blendv_ps, _mm256_cmp_ps, _mm256_set1_ps};
    let index = _mm256_set1_ps(target as f32);
    for h in 0..2 {
        let below = _mm256_cmp_ps::<_CMP_LT_OQ>(score[h], best[h]);
        best[h] = _mm256_blendv_ps(best[h], score[h], below);
        at[h] = _mm256_blendv_ps(at[h], index, below);
    }
}
