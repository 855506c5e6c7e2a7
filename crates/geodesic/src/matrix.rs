//! The distance matrix: an m×n `f32` container (n×n for all pairs, m×n for landmark rows), with a
//! memory check before allocation, symmetrisation with the asymmetry reported, sub-matrices and
//! `.npy` input/output.

use std::path::Path;

use crate::error::{GeodesicError, Result};
use crate::npy;

/// Bytes needed for an m×n `f32` matrix.
pub fn matrix_bytes(rows: usize, cols: usize) -> u64 {
    rows as u64 * cols as u64 * 4
}

/// Memory the operating system says is available now (Linux `MemAvailable`), if known.
pub fn available_memory() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Room left under this process's address-space limit (`ulimit -v`, RLIMIT_AS): the soft limit
/// less the virtual memory in use now; None without a limit (or off Linux).
pub fn address_space_room() -> Option<u64> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits
        .lines()
        .find(|l| l.starts_with("Max address space"))?;
    let soft: u64 = line.split_whitespace().nth(3)?.parse().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let used_kib: u64 = status
        .lines()
        .find(|l| l.starts_with("VmSize:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(soft.saturating_sub(used_kib * 1024))
}

/// What new allocations may use now, and what sets it: 90 % of the available memory, or 90 % of
/// the room under the address-space limit where that is smaller. None when neither is known.
pub fn memory_room() -> Option<(u64, &'static str)> {
    let avail = available_memory().map(|a| (a / 10 * 9, "available memory"));
    let limit = address_space_room().map(|r| (r / 10 * 9, "under the address-space limit"));
    match (avail, limit) {
        (Some(a), Some(l)) => Some(if l.0 < a.0 { l } else { a }),
        (a, l) => a.or(l),
    }
}

/// Refuses, with the estimate, an allocation of `extra + rows × cols × 4` bytes that would not
/// fit in [`memory_room`].
pub fn check_fits(rows: usize, cols: usize, extra: u64) -> Result<()> {
    let need = matrix_bytes(rows, cols) + extra;
    if let Some((room, limit)) = memory_room()
        && need > room
    {
        return Err(GeodesicError::TooLarge {
            rows,
            cols,
            need_mib: need.div_ceil(1 << 20),
            available_mib: room >> 20,
            limit,
        });
    }
    Ok(())
}

/// Refuses, before any of it starts, a job whose parts (each a description and its bytes) would
/// not fit in [`memory_room`] together; the error lists the parts and gives `advice`.
pub fn check_job(job: &str, parts: &[(String, u64)], advice: &str) -> Result<()> {
    let need: u64 = parts.iter().map(|p| p.1).sum();
    if let Some((room, limit)) = memory_room()
        && need > room
    {
        let parts = parts
            .iter()
            .map(|(what, b)| format!("{what} {} MiB", b.div_ceil(1 << 20)))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(GeodesicError::JobTooLarge {
            job: job.to_string(),
            parts,
            need_mib: need.div_ceil(1 << 20),
            available_mib: room >> 20,
            limit,
            advice: advice.to_string(),
        });
    }
    Ok(())
}

/// `len` zeroed f32s, or None where the allocator refuses (instead of aborting the process).
fn try_zeroed(len: usize) -> Option<Vec<f32>> {
    if len == 0 {
        return Some(Vec::new());
    }
    let layout = std::alloc::Layout::array::<f32>(len).ok()?;
    // SAFETY: the layout has a non-zero size; a non-null result is a zeroed block of `len` f32s
    // from the global allocator with f32's alignment, which is what `Vec::from_raw_parts` needs
    // (capacity = length = len; zero bits are 0.0).
    unsafe {
        let p = std::alloc::alloc_zeroed(layout).cast::<f32>();
        (!p.is_null()).then(|| Vec::from_raw_parts(p, len, len))
    }
}

/// How far a square matrix was from symmetric before [`DistanceMatrix::symmetrize`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Asymmetry {
    /// Largest |D(i,j) − D(j,i)|.
    pub max_abs: f32,
    /// Mean |D(i,j) − D(j,i)| over pairs i < j.
    pub mean_abs: f64,
    /// Largest |D(i,j) − D(j,i)| / max(D(i,j), D(j,i)).
    pub max_rel: f32,
}

/// Accumulates [`Asymmetry`] over pairs (D(i,j), D(j,i)), i < j, and gives their mean.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AsymmetryAcc {
    stats: Asymmetry,
    sum: f64,
}

impl AsymmetryAcc {
    /// Records one pair and returns its symmetrised value (x + y)/2.
    #[inline]
    pub(crate) fn pair(&mut self, x: f32, y: f32) -> f32 {
        let d = (x - y).abs();
        if d.is_finite() {
            self.stats.max_abs = self.stats.max_abs.max(d);
            self.sum += d as f64;
            let m = x.max(y);
            if m > 0.0 {
                self.stats.max_rel = self.stats.max_rel.max(d / m);
            }
        }
        0.5 * (x + y)
    }

    /// The statistics of an n×n matrix's n(n−1)/2 pairs.
    pub(crate) fn finish(mut self, n: usize) -> Asymmetry {
        let pairs = n * n.saturating_sub(1) / 2;
        self.stats.mean_abs = if pairs > 0 {
            self.sum / pairs as f64
        } else {
            0.0
        };
        self.stats
    }
}

/// A row-major m×n matrix of `f32` distances (row i: distances from source i).
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f32>,
}

impl DistanceMatrix {
    /// Wraps row-major data.
    pub fn from_rows(rows: usize, cols: usize, data: Vec<f32>) -> Self {
        assert_eq!(
            data.len(),
            rows * cols,
            "{rows}×{cols} needs {} values",
            rows * cols
        );
        DistanceMatrix { rows, cols, data }
    }

    /// The row-major entries, handed over without a copy.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }

    /// A zero matrix, after checking that it fits in memory; an allocation that still fails is
    /// an error, not an abort.
    pub fn zeros(rows: usize, cols: usize) -> Result<Self> {
        check_fits(rows, cols, 0)?;
        let too_large = || GeodesicError::AllocationFailed {
            rows,
            cols,
            need_mib: matrix_bytes(rows, cols).div_ceil(1 << 20),
        };
        let len = rows.checked_mul(cols).ok_or_else(too_large)?;
        let data = try_zeroed(len).ok_or_else(too_large)?;
        Ok(DistanceMatrix { rows, cols, data })
    }

    /// Number of rows (sources).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (vertices).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f32 {
        self.data[i * self.cols + j]
    }

    /// Row i.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// All entries, row-major.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// All entries, row-major, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// The rows of the given sources (an m×n landmark matrix).
    pub fn select_rows(&self, rows: &[u32]) -> DistanceMatrix {
        let mut data = Vec::with_capacity(rows.len() * self.cols);
        for &r in rows {
            data.extend_from_slice(self.row(r as usize));
        }
        DistanceMatrix {
            rows: rows.len(),
            cols: self.cols,
            data,
        }
    }

    /// The square sub-matrix on a vertex subset (rows and columns).
    pub fn select(&self, ids: &[u32]) -> DistanceMatrix {
        let mut data = Vec::with_capacity(ids.len() * ids.len());
        for &i in ids {
            let row = self.row(i as usize);
            data.extend(ids.iter().map(|&j| row[j as usize]));
        }
        DistanceMatrix {
            rows: ids.len(),
            cols: ids.len(),
            data,
        }
    }

    /// Replaces a square matrix by (D + Dᵀ)/2 and reports how asymmetric it was.
    pub fn symmetrize(&mut self) -> Asymmetry {
        assert_eq!(
            self.rows, self.cols,
            "only a square matrix can be symmetrised"
        );
        let n = self.rows;
        let mut acc = AsymmetryAcc::default();
        for i in 0..n {
            for j in i + 1..n {
                let s = acc.pair(self.data[i * n + j], self.data[j * n + i]);
                self.data[i * n + j] = s;
                self.data[j * n + i] = s;
            }
        }
        acc.finish(n)
    }

    /// Writes the matrix as `.npy` (numpy reads it as `float32 (rows, cols)`).
    pub fn write_npy(&self, path: &Path) -> Result<()> {
        npy::write_matrix(path, self.rows, self.cols, &self.data)
    }

    /// Reads a `float32` `.npy` matrix.
    pub fn read_npy(path: &Path) -> Result<Self> {
        let (rows, cols, data) = npy::read_matrix(path)?;
        Ok(DistanceMatrix { rows, cols, data })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetrize_reports_asymmetry() {
        let mut d = DistanceMatrix::from_rows(2, 2, vec![0.0, 1.0, 1.2, 0.0]);
        let a = d.symmetrize();
        assert!((a.max_abs - 0.2).abs() < 1e-6);
        assert!((a.max_rel - 0.2 / 1.2).abs() < 1e-6);
        assert_eq!(d.get(0, 1), 1.1);
        assert_eq!(d.get(1, 0), 1.1);
    }

    #[test]
    fn sub_matrices() {
        let d = DistanceMatrix::from_rows(3, 3, (0..9).map(|x| x as f32).collect());
        assert_eq!(
            d.select_rows(&[2, 0]).as_slice(),
            &[6.0, 7.0, 8.0, 0.0, 1.0, 2.0]
        );
        assert_eq!(d.select(&[0, 2]).as_slice(), &[0.0, 2.0, 6.0, 8.0]);
    }

    #[test]
    fn absurd_requests_are_refused_with_the_estimate() {
        if available_memory().is_some() {
            let e = DistanceMatrix::zeros(1_000_000, 1_000_000)
                .unwrap_err()
                .to_string();
            assert!(e.contains("3814698 MiB"), "{e}");
        }
    }
}
