//! A `.npy` distance matrix memory-mapped read-only: the eigensolver streams it from the page
//! cache, so decomposing a matrix on disk costs no second n² copy in memory.

use std::fs::File;
use std::path::{Path, PathBuf};

use memmap2::Mmap;

use crate::error::Result;
use crate::npy::{self, bad, io};

/// A 2-D little-endian `float32` `.npy` file mapped into memory (row-major).
#[derive(Debug)]
pub struct MappedMatrix {
    map: Mmap,
    offset: usize,
    rows: usize,
    cols: usize,
    path: PathBuf,
}

impl MappedMatrix {
    /// Maps `path`; checks the header (dtype, order, two dimensions) and the file length.
    pub fn open(path: &Path) -> Result<Self> {
        if cfg!(target_endian = "big") {
            return Err(bad(path, "memory-mapped .npy needs a little-endian host"));
        }
        let mut file = File::open(path).map_err(io(path, "cannot open"))?;
        let (shape, offset) = npy::read_header(path, &mut file)?;
        let (rows, cols) = match shape[..] {
            [r, c] => (r, c),
            [n] => (1, n),
            _ => return Err(bad(path, format!("shape {shape:?}: expected 2 dimensions"))),
        };
        // SAFETY: the map is read-only; a file truncated or rewritten by another process while
        // mapped is outside what this reader guards against (as for every mmap reader).
        let map = unsafe { Mmap::map(&file) }.map_err(io(path, "cannot memory-map"))?;
        let need = (rows as u128) * (cols as u128) * 4 + offset as u128;
        if need != map.len() as u128 {
            return Err(bad(
                path,
                format!(
                    "shape ({rows}, {cols}) needs {need} bytes, the file has {}",
                    map.len()
                ),
            ));
        }
        if offset % 4 != 0 {
            return Err(bad(
                path,
                format!("data starts at byte {offset}, not 4-aligned"),
            ));
        }
        Ok(MappedMatrix {
            map,
            offset: offset as usize,
            rows,
            cols,
            path: path.to_path_buf(),
        })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The file it maps.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The entries, row-major, read in place from the mapping.
    pub fn as_slice(&self) -> &[f32] {
        let bytes = &self.map[self.offset..];
        // SAFETY: the mapping is page-aligned and `offset` is a multiple of 4, so the bytes are
        // f32-aligned; every bit pattern is a valid f32; the length was checked in `open`.
        let (head, body, tail) = unsafe { bytes.align_to::<f32>() };
        debug_assert!(head.is_empty() && tail.is_empty());
        body
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_what_was_written() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        npy::write_matrix(&p, 3, 4, &data).unwrap();
        let m = MappedMatrix::open(&p).unwrap();
        assert_eq!((m.rows(), m.cols()), (3, 4));
        assert_eq!(m.as_slice(), &data[..]);
    }

    #[test]
    fn refuses_a_truncated_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        npy::write_matrix(&p, 3, 3, &[1.0; 9]).unwrap();
        let len = std::fs::metadata(&p).unwrap().len();
        let f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
        f.set_len(len - 4).unwrap();
        let e = MappedMatrix::open(&p).unwrap_err().to_string();
        assert!(e.contains("d.npy") && e.contains("needs"), "{e}");
    }
}
