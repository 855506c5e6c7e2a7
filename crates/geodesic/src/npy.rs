//! `.npy` files (NumPy format 1.0) of little-endian `float32` in C order: whole matrices, and a
//! row-streaming writer that never holds more than one block in memory.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use crate::error::{GeodesicError, Result};

const MAGIC: &[u8] = b"\x93NUMPY";

/// The header of a `float32` array of `shape`, padded so the data starts on a 64-byte boundary.
pub fn header(shape: &[usize]) -> Vec<u8> {
    header_of("<f4", shape)
}

/// The header of an array of NumPy dtype `descr` (`<f4`, `<u4`, …) and `shape`, padded so the
/// data starts on a 64-byte boundary.
pub fn header_of(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims = match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {dims}, }}");
    let unpadded = MAGIC.len() + 2 + 2 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut h = Vec::with_capacity(MAGIC.len() + 4 + dict.len());
    h.extend_from_slice(MAGIC);
    h.extend_from_slice(&[1, 0]);
    h.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h
}

pub(crate) fn io<'a>(
    path: &'a Path,
    message: &'static str,
) -> impl FnOnce(std::io::Error) -> GeodesicError + 'a {
    move |source| GeodesicError::Io {
        path: path.to_path_buf(),
        message,
        source,
    }
}

pub(crate) fn bad(path: &Path, message: impl Into<String>) -> GeodesicError {
    GeodesicError::Npy {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// What a `.npy` header says: the dtype (`'<f4'`, …), the storage order and the shape.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NpyHeader {
    /// NumPy's dtype string, e.g. `<f4`.
    pub descr: String,
    /// Column-major (Fortran) storage.
    pub fortran: bool,
    /// The shape (empty for a scalar).
    pub shape: Vec<usize>,
}

/// The first bytes of a `.npy` file (at least 10; 12 for format 2 and 3): the length of the
/// header dictionary and the byte where it starts.
pub fn parse_preamble(pre: &[u8]) -> std::result::Result<(usize, usize), String> {
    if pre.len() < 10 {
        return Err("not a .npy file (too short)".into());
    }
    if &pre[..6] != MAGIC {
        return Err("not a .npy file (bad magic)".into());
    }
    match pre[6] {
        1 => Ok((u16::from_le_bytes([pre[8], pre[9]]) as usize, 10)),
        2 | 3 if pre.len() >= 12 => Ok((
            u32::from_le_bytes([pre[8], pre[9], pre[10], pre[11]]) as usize,
            12,
        )),
        2 | 3 => Err("truncated header".into()),
        v => Err(format!("unsupported .npy version {v}")),
    }
}

/// Parses the header dictionary (`{'descr': '<f4', 'fortran_order': False, 'shape': (3, 4), }`).
pub fn parse_header_dict(h: &str) -> std::result::Result<NpyHeader, String> {
    let field = |key: &str| h.split(key).nth(1).map(str::trim_start);
    let descr = field("'descr':")
        .and_then(|r| r.split('\'').nth(1))
        .ok_or("no dtype in header")?
        .to_string();
    let fortran = field("'fortran_order':").is_some_and(|r| r.starts_with("True"));
    let shape_s = field("'shape':")
        .and_then(|r| r.split('(').nth(1))
        .and_then(|r| r.split(')').next())
        .ok_or("no shape in header")?;
    let shape = shape_s
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| format!("bad shape {shape_s:?}"))
        })
        .collect::<std::result::Result<Vec<_>, _>>()?;
    Ok(NpyHeader {
        descr,
        fortran,
        shape,
    })
}

/// Parses a `.npy` header of a C-order little-endian `float32` array; returns the shape and the
/// byte offset of the data.
pub fn read_header(path: &Path, file: &mut File) -> Result<(Vec<usize>, u64)> {
    let (header, offset) = read_any_header(path, file)?;
    if header.descr != "<f4" {
        return Err(bad(
            path,
            format!(
                "dtype {:?}: expected little-endian float32 ('<f4')",
                header.descr
            ),
        ));
    }
    Ok((header.shape, offset))
}

/// Parses a `.npy` header of a C-order array of any dtype; returns it and the byte offset of
/// the data.
fn read_any_header(path: &Path, file: &mut File) -> Result<(NpyHeader, u64)> {
    let mut pre = Vec::with_capacity(12);
    Read::by_ref(file)
        .take(12)
        .read_to_end(&mut pre)
        .map_err(io(path, "cannot read"))?;
    let (hlen, start) = parse_preamble(&pre).map_err(|m| bad(path, m))?;
    if hlen > 1 << 20 {
        return Err(bad(path, format!("header of {hlen} bytes")));
    }
    file.seek(SeekFrom::Start(start as u64))
        .map_err(io(path, "cannot seek"))?;
    let mut h = vec![0u8; hlen];
    file.read_exact(&mut h)
        .map_err(|_| bad(path, "truncated header"))?;
    let header = parse_header_dict(&String::from_utf8_lossy(&h)).map_err(|m| bad(path, m))?;
    if header.fortran {
        return Err(bad(path, "Fortran-order arrays are not supported"));
    }
    Ok((header, (start + hlen) as u64))
}

/// Reads a 1-D little-endian integer `.npy` array (`<u4`, `<i4`, `<u8` or `<i8`, as numpy
/// writes vertex ids) as `u32`s; an error names the first entry that is negative or too large.
pub fn read_ids(path: &Path) -> Result<Vec<u32>> {
    let mut file = File::open(path).map_err(io(path, "cannot open"))?;
    let (header, offset) = read_any_header(path, &mut file)?;
    let [n] = header.shape[..] else {
        return Err(bad(
            path,
            format!("shape {:?}: expected one dimension", header.shape),
        ));
    };
    let (size, signed) = match header.descr.as_str() {
        "<u4" => (4, false),
        "<i4" => (4, true),
        "<u8" => (8, false),
        "<i8" => (8, true),
        d => {
            return Err(bad(
                path,
                format!(
                    "dtype {d:?}: expected little-endian integers ('<u4', '<i4', '<u8', '<i8')"
                ),
            ));
        }
    };
    let len = file.metadata().map_err(io(path, "cannot stat"))?.len();
    if (n as u128) * size as u128 + offset as u128 != len as u128 {
        return Err(bad(
            path,
            format!("{len} bytes for {n} entries of {size} bytes after a {offset}-byte header"),
        ));
    }
    let mut bytes = Vec::with_capacity(n * size);
    file.read_to_end(&mut bytes)
        .map_err(io(path, "cannot read"))?;
    bytes
        .chunks_exact(size)
        .enumerate()
        .map(|(i, b)| {
            let mut w = [0u8; 8];
            w[..size].copy_from_slice(b);
            let negative = signed && b[size - 1] & 0x80 != 0;
            let v = u64::from_le_bytes(w);
            u32::try_from(v)
                .ok()
                .filter(|_| !negative)
                .ok_or_else(|| bad(path, format!("entry {i} is not a vertex id (out of range)")))
        })
        .collect()
}

/// Reads a 2-D `float32` `.npy` file: (rows, cols, row-major data).
pub fn read_matrix(path: &Path) -> Result<(usize, usize, Vec<f32>)> {
    let mut file = File::open(path).map_err(io(path, "cannot open"))?;
    let (shape, offset) = read_header(path, &mut file)?;
    let (rows, cols) = match shape[..] {
        [r, c] => (r, c),
        [n] => (1, n),
        _ => return Err(bad(path, format!("shape {shape:?}: expected 2 dimensions"))),
    };
    let len = file.metadata().map_err(io(path, "cannot stat"))?.len();
    let need = (rows as u128) * (cols as u128) * 4 + offset as u128;
    if need != len as u128 {
        return Err(bad(
            path,
            format!("shape ({rows}, {cols}) needs {need} bytes, the file has {len}"),
        ));
    }
    file.seek(SeekFrom::Start(offset))
        .map_err(io(path, "cannot seek"))?;
    // Read through a small buffer: no second n² copy of the bytes.
    let mut data = vec![0.0f32; rows * cols];
    let mut bytes = vec![0u8; 1 << 20];
    for values in data.chunks_mut(bytes.len() / 4) {
        let bytes = &mut bytes[..values.len() * 4];
        file.read_exact(bytes).map_err(io(path, "cannot read"))?;
        for (v, b) in values.iter_mut().zip(bytes.chunks_exact(4)) {
            *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
    }
    Ok((rows, cols, data))
}

/// Writes rows of a `rows × cols` `float32` matrix to a `.npy` file as they come: the header
/// first, then each block appended; [`NpyRowWriter::finish`] checks the count and moves the
/// temporary file into place, so an interrupted run never leaves a partial `path`.
pub struct NpyRowWriter {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
    cols: usize,
    rows: usize,
    written: usize,
    /// Byte offset of the first value (after the header).
    data_start: u64,
    /// Rows written in place ([`NpyRowWriter::write_row`]), so each counts once (empty until
    /// the first).
    placed: Vec<bool>,
}

/// `values` as little-endian bytes, the `.npy` payload.
/// The little-endian bytes of `values`: a view of them where the machine is little-endian.
fn le_bytes(values: &[f32]) -> std::borrow::Cow<'_, [u8]> {
    #[cfg(target_endian = "little")]
    {
        // SAFETY: any f32 is 4 initialised bytes, u8 has alignment 1, and the view borrows
        // `values` for its whole life; on a little-endian machine they are the file's bytes.
        std::borrow::Cow::Borrowed(unsafe {
            std::slice::from_raw_parts(values.as_ptr().cast::<u8>(), std::mem::size_of_val(values))
        })
    }
    #[cfg(not(target_endian = "little"))]
    {
        std::borrow::Cow::Owned(values.iter().flat_map(|v| v.to_le_bytes()).collect())
    }
}

impl NpyRowWriter {
    /// Starts a file for a `rows × cols` matrix.
    pub fn create(path: &Path, rows: usize, cols: usize) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&tmp)
            .map_err(io(path, "cannot create"))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        let head = header(&[rows, cols]);
        out.write_all(&head).map_err(io(path, "cannot write"))?;
        Ok(NpyRowWriter {
            path: path.to_path_buf(),
            tmp,
            out: Some(out),
            cols,
            rows,
            written: 0,
            data_start: head.len() as u64,
            placed: Vec::new(),
        })
    }

    /// Appends whole rows (a multiple of `cols` values).
    pub fn write_rows(&mut self, block: &[f32]) -> Result<()> {
        assert_eq!(block.len() % self.cols.max(1), 0, "a block of whole rows");
        let out = self.out.as_mut().expect("not finished");
        out.write_all(&le_bytes(block))
            .map_err(io(&self.path, "cannot write"))?;
        self.written += block.len() / self.cols.max(1);
        Ok(())
    }

    /// Writes row `row` in place (rows may come in any order; the file is sized for all of
    /// them). Use either this or [`NpyRowWriter::write_rows`] for one file, not both.
    pub fn write_row(&mut self, row: usize, values: &[f32]) -> Result<()> {
        use std::io::{Seek, SeekFrom};
        assert_eq!(values.len(), self.cols, "a whole row");
        assert!(row < self.rows, "row {row} of {}", self.rows);
        let offset = self.data_start + (row * self.cols * 4) as u64;
        let out = self.out.as_mut().expect("not finished");
        out.seek(SeekFrom::Start(offset))
            .and_then(|_| out.write_all(&le_bytes(values)))
            .map_err(io(&self.path, "cannot write"))?;
        if self.placed.is_empty() {
            self.placed = vec![false; self.rows];
        }
        if !std::mem::replace(&mut self.placed[row], true) {
            self.written += 1;
        }
        Ok(())
    }

    /// Flushes, checks that every row was written, and renames the file into place.
    pub fn finish(self) -> Result<()> {
        self.finish_with(|_, _| Ok(()))
    }

    /// Like [`NpyRowWriter::finish`], first running `f` on the complete temporary file (opened
    /// for reading and writing; the data starts at the given byte offset), so that a failure in
    /// `f` leaves nothing at the destination either.
    pub fn finish_with<T>(mut self, f: impl FnOnce(&mut File, u64) -> Result<T>) -> Result<T> {
        if self.written != self.rows {
            return Err(GeodesicError::Invalid(format!(
                "{}: {} of {} rows written",
                self.path.display(),
                self.written,
                self.rows
            )));
        }
        let out = self.out.take().expect("not finished");
        let result = (|| {
            let mut file = out.into_inner().map_err(|e| GeodesicError::Io {
                path: self.path.clone(),
                message: "cannot flush",
                source: e.into_error(),
            })?;
            let value = f(&mut file, self.data_start)?;
            file.sync_all().map_err(io(&self.path, "cannot sync"))?;
            std::fs::rename(&self.tmp, &self.path)
                .map_err(io(&self.path, "cannot rename into place"))?;
            Ok(value)
        })();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }
}

/// Reads `rows × width` values starting at (`row0`, `col0`) of a row-major `n`-column matrix whose
/// data starts at byte `offset`.
fn read_tile(
    file: &mut File,
    offset: u64,
    n: usize,
    (row0, col0): (usize, usize),
    (rows, width): (usize, usize),
    out: &mut Vec<f32>,
) -> std::io::Result<()> {
    out.clear();
    let mut buf = vec![0u8; width * 4];
    for r in row0..row0 + rows {
        file.seek(SeekFrom::Start(offset + ((r * n + col0) * 4) as u64))?;
        file.read_exact(&mut buf)?;
        out.extend(
            buf.chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        );
    }
    Ok(())
}

/// Writes a tile back (the inverse of [`read_tile`]).
fn write_tile(
    file: &mut File,
    offset: u64,
    n: usize,
    (row0, col0): (usize, usize),
    width: usize,
    data: &[f32],
) -> std::io::Result<()> {
    let mut buf = Vec::with_capacity(width * 4);
    for (k, row) in data.chunks_exact(width).enumerate() {
        buf.clear();
        for v in row {
            buf.extend_from_slice(&v.to_le_bytes());
        }
        file.seek(SeekFrom::Start(
            offset + (((row0 + k) * n + col0) * 4) as u64,
        ))?;
        file.write_all(&buf)?;
    }
    Ok(())
}

/// Replaces the square `n × n` matrix stored in `file` (data at byte `offset`) by (D + Dᵀ)/2, one
/// pair of `tile × tile` blocks at a time, so memory stays O(tile²) whatever n is.
pub fn symmetrize_file(
    path: &Path,
    file: &mut File,
    offset: u64,
    n: usize,
    tile: usize,
) -> Result<crate::matrix::Asymmetry> {
    let mut acc = crate::matrix::AsymmetryAcc::default();
    pair_up_file(path, file, offset, n, tile, |_, _, a, b| acc.pair(a, b))?;
    Ok(acc.finish(n))
}

/// Makes the square `n × n` matrix stored in `file` symmetric by copying each entry (i, j) with
/// `rank[i] < rank[j]` over its transpose (the file counterpart of
/// [`FimSolver::marching_all_pairs`](crate::fim::FimSolver::marching_all_pairs)'s last step), in
/// tiles like [`symmetrize_file`].
pub fn mirror_file_by_rank(
    path: &Path,
    file: &mut File,
    offset: u64,
    n: usize,
    tile: usize,
    rank: &[u32],
) -> Result<()> {
    assert_eq!(rank.len(), n);
    pair_up_file(path, file, offset, n, tile, |i, j, a, b| {
        if rank[i] < rank[j] { a } else { b }
    })
}

/// Replaces both (i, j) and (j, i), i < j, of the square `n × n` matrix stored in `file` by
/// `pair(i, j, d_ij, d_ji)`, one pair of `tile × tile` blocks at a time.
fn pair_up_file(
    path: &Path,
    file: &mut File,
    offset: u64,
    n: usize,
    tile: usize,
    mut pair: impl FnMut(usize, usize, f32, f32) -> f32,
) -> Result<()> {
    let tile = tile.max(1);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let err = io(path, "cannot symmetrise");
    let run = (|| -> std::io::Result<()> {
        for i0 in (0..n).step_by(tile) {
            let hi = tile.min(n - i0);
            for j0 in (i0..n).step_by(tile) {
                let wj = tile.min(n - j0);
                read_tile(file, offset, n, (i0, j0), (hi, wj), &mut a)?;
                if i0 == j0 {
                    for r in 0..hi {
                        for c in r + 1..wj {
                            let s = pair(i0 + r, i0 + c, a[r * wj + c], a[c * wj + r]);
                            a[r * wj + c] = s;
                            a[c * wj + r] = s;
                        }
                    }
                    write_tile(file, offset, n, (i0, j0), wj, &a)?;
                } else {
                    read_tile(file, offset, n, (j0, i0), (wj, hi), &mut b)?;
                    for r in 0..hi {
                        for c in 0..wj {
                            let s = pair(i0 + r, j0 + c, a[r * wj + c], b[c * hi + r]);
                            a[r * wj + c] = s;
                            b[c * hi + r] = s;
                        }
                    }
                    write_tile(file, offset, n, (i0, j0), wj, &a)?;
                    write_tile(file, offset, n, (j0, i0), hi, &b)?;
                }
            }
        }
        Ok(())
    })();
    run.map_err(err)
}

impl Drop for NpyRowWriter {
    fn drop(&mut self) {
        if self.out.is_some() {
            self.out = None;
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes a whole row-major `rows × cols` matrix.
pub fn write_matrix(path: &Path, rows: usize, cols: usize, data: &[f32]) -> Result<()> {
    assert_eq!(data.len(), rows * cols);
    let mut w = NpyRowWriter::create(path, rows, cols)?;
    for block in data.chunks((1 << 22).max(cols) / cols.max(1) * cols.max(1)) {
        w.write_rows(block)?;
    }
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_id_arrays_are_read_in_every_width_and_bad_ones_named() {
        let dir = tempfile::tempdir().unwrap();
        let write = |name: &str, descr: &str, shape: &[usize], payload: &[u8]| {
            let p = dir.path().join(name);
            let mut bytes = header_of(descr, shape);
            bytes.extend_from_slice(payload);
            std::fs::write(&p, bytes).unwrap();
            p
        };
        let ids = [3u32, 0, 7, 4_000_000_000];
        let u4: Vec<u8> = ids.iter().flat_map(|v| v.to_le_bytes()).collect();
        let u8s: Vec<u8> = ids
            .iter()
            .flat_map(|&v| u64::from(v).to_le_bytes())
            .collect();
        assert_eq!(read_ids(&write("a.npy", "<u4", &[4], &u4)).unwrap(), ids);
        assert_eq!(read_ids(&write("b.npy", "<i8", &[4], &u8s)).unwrap(), ids);
        assert_eq!(read_ids(&write("c.npy", "<u8", &[4], &u8s)).unwrap(), ids);
        let small: Vec<u8> = [5i32, 6].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(
            read_ids(&write("d.npy", "<i4", &[2], &small)).unwrap(),
            [5, 6]
        );
        let negative: Vec<u8> = [5i64, -1].iter().flat_map(|v| v.to_le_bytes()).collect();
        let e = read_ids(&write("e.npy", "<i8", &[2], &negative)).unwrap_err();
        assert!(e.to_string().contains("entry 1"), "{e}");
        let e = read_ids(&write("f.npy", "<u8", &[1], &(1u64 << 40).to_le_bytes())).unwrap_err();
        assert!(e.to_string().contains("entry 0"), "{e}");
        let e = read_ids(&write("g.npy", "<f4", &[1], &1f32.to_le_bytes())).unwrap_err();
        assert!(e.to_string().contains("<f4"), "{e}");
        let e = read_ids(&write("h.npy", "<u4", &[2, 2], &u4)).unwrap_err();
        assert!(e.to_string().contains("one dimension"), "{e}");
        let e = read_ids(&write("i.npy", "<u4", &[5], &u4)).unwrap_err();
        assert!(e.to_string().contains("5 entries"), "{e}");
    }

    #[test]
    fn round_trip_and_alignment() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let data: Vec<f32> = (0..12).map(|i| i as f32 * 0.5).collect();
        write_matrix(&p, 3, 4, &data).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        assert_eq!((bytes.len() - 48) % 64, 0);
        assert_eq!(header(&[3, 4]).len() % 64, 0);
        let (r, c, back) = read_matrix(&p).unwrap();
        assert_eq!((r, c), (3, 4));
        assert_eq!(back, data);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn rows_written_in_place_in_any_order() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let (rows, cols) = (5, 3);
        let data: Vec<f32> = (0..rows * cols).map(|i| i as f32 * 0.5).collect();
        let mut w = NpyRowWriter::create(&p, rows, cols).unwrap();
        for r in [3, 0, 4, 1, 3, 2] {
            w.write_row(r, &data[r * cols..(r + 1) * cols]).unwrap();
        }
        w.finish().unwrap();
        assert_eq!(read_matrix(&p).unwrap(), (rows, cols, data.clone()));
        // A row never written: an error, and nothing at the destination.
        let q = dir.path().join("e.npy");
        let mut w = NpyRowWriter::create(&q, rows, cols).unwrap();
        for r in [0, 1, 2, 4, 4] {
            w.write_row(r, &data[r * cols..(r + 1) * cols]).unwrap();
        }
        assert!(w.finish().unwrap_err().to_string().contains("4 of 5 rows"));
        assert!(!q.exists());
    }

    #[test]
    fn unfinished_writer_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let mut w = NpyRowWriter::create(&p, 2, 2).unwrap();
        w.write_rows(&[1.0, 2.0]).unwrap();
        assert!(w.finish().is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn tiled_symmetrisation_matches_in_memory() {
        let dir = tempfile::tempdir().unwrap();
        let n = 37;
        let data: Vec<f32> = (0..n * n)
            .map(|i| ((i * 7919) % 1000) as f32 * 0.01)
            .collect();
        let mut whole = crate::matrix::DistanceMatrix::from_rows(n, n, data.clone());
        let want = whole.symmetrize();
        for tile in [1, 5, 16, 37, 100] {
            let p = dir.path().join(format!("s{tile}.npy"));
            let mut w = NpyRowWriter::create(&p, n, n).unwrap();
            w.write_rows(&data).unwrap();
            let got = w
                .finish_with(|f, off| symmetrize_file(&p, f, off, n, tile))
                .unwrap();
            let (_, _, back) = read_matrix(&p).unwrap();
            assert!(back == whole.as_slice(), "tile {tile}");
            assert_eq!(got.max_abs, want.max_abs);
            assert!((got.mean_abs - want.mean_abs).abs() < 1e-9);
        }
    }

    #[test]
    fn header_parts() {
        let h = header(&[3, 4]);
        let (hlen, start) = parse_preamble(&h).unwrap();
        assert_eq!((start + hlen) % 64, 0);
        let d = parse_header_dict(std::str::from_utf8(&h[start..start + hlen]).unwrap()).unwrap();
        assert_eq!(
            (d.descr.as_str(), d.fortran, d.shape),
            ("<f4", false, vec![3, 4])
        );
        let d =
            parse_header_dict("{'descr': '<f8', 'fortran_order': True, 'shape': (5,), }").unwrap();
        assert_eq!(
            (d.descr.as_str(), d.fortran, d.shape),
            ("<f8", true, vec![5])
        );
        assert!(
            parse_preamble(b"\x93NUMPX\x01\x00\x10\x00")
                .unwrap_err()
                .contains("magic")
        );
        assert!(
            parse_header_dict("{'descr': '<f4', 'shape': (a, 2)}")
                .unwrap_err()
                .contains("bad shape")
        );
    }

    #[test]
    fn refuses_other_dtypes_and_sizes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.npy");
        let mut h = header(&[2, 2]);
        h.extend_from_slice(&[0u8; 12]);
        std::fs::write(&p, &h).unwrap();
        assert!(read_matrix(&p).unwrap_err().to_string().contains("needs"));
    }
}
