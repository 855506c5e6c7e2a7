//! `.npz` files (a zip of `.npy` arrays). Output stored uncompressed, as `numpy.savez` writes:
//! the eigenvalues as `values` (k,) and the eigenvectors as `vectors` (n, k), float64. Input:
//! any numeric array of `numpy.savez` or `savez_compressed` ([`read_arrays`]), as float64.

use std::io::Write;
use std::path::Path;

use crate::eigen::Spectrum;
use crate::error::{Result, SpectralError};
use isoscope_geodesic::npy::{NpyHeader, parse_header_dict, parse_preamble};

/// One `.npy` file: a float64 array of `shape` (Fortran order when `fortran`).
fn npy_f64(shape: &[usize], fortran: bool, data: &[f64]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    // Magic (6) + version (2) + length (2) + header + '\n', padded to a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * data.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// CRC-32 (IEEE), as zip needs.
fn crc32(bytes: &[u8]) -> u32 {
    let table: Vec<u32> = (0..256u32)
        .map(|i| {
            (0..8).fold(i, |c, _| {
                if c & 1 != 0 {
                    0xedb8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                }
            })
        })
        .collect();
    !bytes.iter().fold(!0u32, |c, &b| {
        table[((c ^ b as u32) & 0xff) as usize] ^ (c >> 8)
    })
}

/// Writes `files` (name, contents) as a zip archive with stored (uncompressed) entries.
fn write_zip(w: &mut dyn Write, files: &[(&str, Vec<u8>)]) -> std::io::Result<()> {
    let too_big = || std::io::Error::other("npz entry over 4 GiB (zip64 is not written)");
    let mut offset = 0u32;
    let mut central = Vec::new();
    for (name, data) in files {
        let crc = crc32(data);
        let size = u32::try_from(data.len()).map_err(|_| too_big())?;
        let mut local = Vec::new();
        local.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        local.extend_from_slice(&20u16.to_le_bytes()); // version needed
        local.extend_from_slice(&0u16.to_le_bytes()); // flags
        local.extend_from_slice(&0u16.to_le_bytes()); // stored
        local.extend_from_slice(&0u16.to_le_bytes()); // time
        local.extend_from_slice(&0x21u16.to_le_bytes()); // date 1980-01-01
        local.extend_from_slice(&crc.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&size.to_le_bytes());
        local.extend_from_slice(&(name.len() as u16).to_le_bytes());
        local.extend_from_slice(&0u16.to_le_bytes());
        local.extend_from_slice(name.as_bytes());
        w.write_all(&local)?;
        w.write_all(data)?;
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // made by
        central.extend_from_slice(&local[4..30]);
        central.extend_from_slice(&0u16.to_le_bytes()); // comment
        central.extend_from_slice(&0u16.to_le_bytes()); // disk
        central.extend_from_slice(&0u16.to_le_bytes()); // internal attributes
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
        offset = offset
            .checked_add(local.len() as u32)
            .and_then(|o| o.checked_add(size))
            .ok_or_else(too_big)?;
    }
    w.write_all(&central)?;
    let mut end = Vec::new();
    end.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    end.extend_from_slice(&(files.len() as u16).to_le_bytes());
    end.extend_from_slice(&(files.len() as u16).to_le_bytes());
    end.extend_from_slice(&(central.len() as u32).to_le_bytes());
    end.extend_from_slice(&offset.to_le_bytes());
    end.extend_from_slice(&0u16.to_le_bytes());
    w.write_all(&end)
}

/// Writes a spectrum to `path` (temporary file, then rename): `values` (k,), `vectors` (n, k).
pub fn write_spectrum(path: &Path, spectrum: &Spectrum) -> isoscope_mesh::Result<()> {
    let values = npy_f64(&[spectrum.k()], false, &spectrum.values);
    // The vectors are stored column by column: a Fortran-order (n, k) array.
    let vectors = npy_f64(&[spectrum.n, spectrum.k()], true, &spectrum.vectors);
    isoscope_mesh::io::atomic_write(path, |w| {
        write_zip(w, &[("values.npy", values), ("vectors.npy", vectors)])
    })
}

/// Reads a spectrum that [`write_spectrum`] wrote (`values` (k,), `vectors` (n, k)).
pub fn read_spectrum(path: &Path) -> Result<Spectrum> {
    let arrays = read_arrays(path)?;
    let get = |name: &str| {
        arrays
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| file_error(path, format!("no {name}.npy in the archive")))
    };
    let (values, vectors) = (get("values")?, get("vectors")?);
    let k = values.data.len();
    let (n, kv) = match vectors.shape[..] {
        [n, kv] => (n, kv),
        _ => {
            return Err(file_error(
                path,
                format!("vectors of shape {:?}", vectors.shape),
            ));
        }
    };
    if values.shape.len() != 1 || kv != k {
        return Err(file_error(
            path,
            format!("{k} values for {kv} vectors (shape {:?})", vectors.shape),
        ));
    }
    // Stored row-major by read_arrays; the spectrum holds its vectors column by column.
    let vectors = (0..k)
        .flat_map(|j| (0..n).map(move |i| vectors.data[i * k + j]))
        .collect();
    Ok(Spectrum {
        values: values.data.clone(),
        vectors,
        n,
    })
}

/// One array read from an `.npz`: its name (without `.npy`), shape and values in C order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpzArray {
    /// The array's name in the archive.
    pub name: String,
    /// Its shape (empty for a scalar).
    pub shape: Vec<usize>,
    /// Its values, row-major (C order), converted to f64.
    pub data: Vec<f64>,
}

impl NpzArray {
    /// Column `j` of a 2-D array (or the whole of a 1-D one when `j == 0`).
    pub fn column(&self, j: usize) -> Option<Vec<f64>> {
        match self.shape[..] {
            [n] if j == 0 => Some(self.data[..n].to_vec()),
            [n, k] if j < k => Some((0..n).map(|i| self.data[i * k + j]).collect()),
            _ => None,
        }
    }
}

fn file_error(path: &Path, message: impl Into<String>) -> SpectralError {
    SpectralError::File {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// Parses one `.npy` member; `what` names it in errors.
fn parse_npy(bytes: &[u8], path: &Path, what: &str) -> Result<(Vec<usize>, Vec<f64>)> {
    let bad = |m: String| file_error(path, format!("{what}: {m}"));
    let (hlen, start) = parse_preamble(bytes).map_err(bad)?;
    let header = bytes
        .get(start..start + hlen)
        .ok_or_else(|| bad("truncated header".into()))?;
    let NpyHeader {
        descr,
        fortran,
        shape,
    } = parse_header_dict(&String::from_utf8_lossy(header)).map_err(bad)?;
    let shape_s = format!("{shape:?}");
    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let count = count.ok_or_else(|| bad(format!("shape {shape_s} overflows")))?;
    let body = &bytes[start + hlen..];
    type Conv = fn(&[u8]) -> f64;
    let (size, conv): (usize, Conv) = match descr.as_str() {
        "<f8" => (8, |b| f64::from_le_bytes(b.try_into().unwrap())),
        "<f4" => (4, |b| f32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i8" => (8, |b| i64::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i4" => (4, |b| i32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<u8" => (8, |b| u64::from_le_bytes(b.try_into().unwrap()) as f64),
        "<u4" => (4, |b| u32::from_le_bytes(b.try_into().unwrap()) as f64),
        "<i2" => (2, |b| i16::from_le_bytes(b.try_into().unwrap()) as f64),
        "<u2" => (2, |b| u16::from_le_bytes(b.try_into().unwrap()) as f64),
        "|u1" | "|b1" => (1, |b| b[0] as f64),
        "|i1" => (1, |b| b[0] as i8 as f64),
        d => return Err(bad(format!("dtype {d:?} is not a little-endian number"))),
    };
    if body.len() != count * size {
        return Err(bad(format!(
            "shape {shape_s} of {descr} needs {} bytes, the member has {}",
            count * size,
            body.len()
        )));
    }
    let mut data: Vec<f64> = body.chunks_exact(size).map(conv).collect();
    if fortran && shape.len() == 2 {
        let (r, c) = (shape[0], shape[1]);
        data = (0..r * c).map(|i| data[(i % c) * r + i / c]).collect();
    } else if fortran && shape.len() > 2 {
        return Err(bad("Fortran-order arrays of more than 2 dimensions".into()));
    }
    Ok((shape, data))
}

/// Reads every array of an `.npz` file (stored or deflate-compressed members).
pub fn read_arrays(path: &Path) -> Result<Vec<NpzArray>> {
    let file =
        std::fs::File::open(path).map_err(|e| file_error(path, format!("cannot open: {e}")))?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file))
        .map_err(|e| file_error(path, format!("not an .npz (zip) archive: {e}")))?;
    let mut out = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let mut member = zip
            .by_index(i)
            .map_err(|e| file_error(path, format!("member {i}: {e}")))?;
        let name = member
            .name()
            .map_err(|e| file_error(path, format!("member {i}: {e}")))?
            .to_string();
        let mut bytes = Vec::with_capacity(member.size().min(1 << 30) as usize);
        std::io::Read::read_to_end(&mut member, &mut bytes)
            .map_err(|e| file_error(path, format!("{name}: {e}")))?;
        let (shape, data) = parse_npy(&bytes, path, &name)?;
        out.push(NpzArray {
            name: name.strip_suffix(".npy").unwrap_or(&name).to_string(),
            shape,
            data,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_reference_value() {
        assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
    }

    #[test]
    fn npy_header_is_aligned() {
        let b = npy_f64(&[3, 2], true, &[0.0; 6]);
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(b.len(), 10 + hlen + 48);
    }

    #[test]
    fn reads_back_what_it_writes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.npz");
        let spectrum = Spectrum {
            n: 3,
            values: vec![5.0, -2.0],
            vectors: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        };
        write_spectrum(&p, &spectrum).unwrap();
        let a = read_arrays(&p).unwrap();
        assert_eq!(a[0].name, "values");
        assert_eq!(a[0].data, vec![5.0, -2.0]);
        assert_eq!(a[1].shape, vec![3, 2]);
        assert_eq!(a[1].column(1).unwrap(), vec![4.0, 5.0, 6.0]);
        assert_eq!(read_spectrum(&p).unwrap(), spectrum, "bit for bit");
        let e = read_arrays(&dir.path().join("missing.npz")).unwrap_err();
        assert!(e.to_string().contains("missing.npz"), "{e}");
        std::fs::write(&p, b"not a zip").unwrap();
        assert!(read_arrays(&p).unwrap_err().to_string().contains("zip"));
    }
}
