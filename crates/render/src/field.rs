//! Per-vertex scalar fields: what kind they are (sequential, signed, mask), their default colour
//! range, their histogram, and reading them from `.npz` arrays and PLY vertex properties.

use std::path::Path;

use crate::RenderError;
use crate::colormap::Colormap;

type Result<T> = std::result::Result<T, RenderError>;

fn bad(message: String) -> RenderError {
    RenderError::Field(message)
}

/// How a field is read, which picks its default colormap and range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    /// Non-negative or arbitrary magnitudes (distances, errors): viridis, min to max.
    Sequential,
    /// Signed values (eigenvectors): diverging, symmetric about zero.
    Signed,
    /// Labels or a mask (small non-negative integers): categorical.
    Mask,
}

/// A named per-vertex scalar field.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    /// Its name in the field list.
    pub name: String,
    /// One value per vertex (NaN or ±inf: no value, drawn grey).
    pub values: Vec<f32>,
    /// How it is coloured by default.
    pub kind: FieldKind,
}

impl Field {
    /// A field whose kind is guessed from its values (integers 0–9 → mask, both signs → signed).
    pub fn new(name: impl Into<String>, values: Vec<f32>) -> Self {
        let kind = guess_kind(&values);
        Field {
            name: name.into(),
            values,
            kind,
        }
    }

    /// A field of the given kind.
    pub fn with_kind(name: impl Into<String>, values: Vec<f32>, kind: FieldKind) -> Self {
        Field {
            name: name.into(),
            values,
            kind,
        }
    }

    /// Smallest and largest finite value ((0, 1) when there is none).
    pub fn min_max(&self) -> (f32, f32) {
        let (lo, hi) = self
            .values
            .iter()
            .filter(|v| v.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        if lo > hi { (0.0, 1.0) } else { (lo, hi) }
    }

    /// The colormap a field of this kind starts with.
    pub fn default_colormap(&self) -> Colormap {
        match self.kind {
            FieldKind::Sequential => Colormap::Viridis,
            FieldKind::Signed => Colormap::Diverging,
            FieldKind::Mask => Colormap::Categorical,
        }
    }

    /// The colour range it starts with: min–max, or ±max|v| for a signed field.
    pub fn default_range(&self) -> (f32, f32) {
        let (lo, hi) = self.min_max();
        match self.kind {
            FieldKind::Signed => {
                let m = lo.abs().max(hi.abs()).max(1e-12);
                (-m, m)
            }
            _ if hi > lo => (lo, hi),
            _ => (lo, lo + 1.0),
        }
    }

    /// Counts of finite values in `bins` equal bins over `range` (values outside are clamped).
    pub fn histogram(&self, range: (f32, f32), bins: usize) -> Vec<u32> {
        let mut h = vec![0u32; bins.max(1)];
        let span = (range.1 - range.0).max(1e-30);
        for &v in self.values.iter().filter(|v| v.is_finite()) {
            let b = (((v - range.0) / span) * bins as f32).floor();
            h[(b.max(0.0) as usize).min(bins - 1)] += 1;
        }
        h
    }
}

fn guess_kind(values: &[f32]) -> FieldKind {
    let finite = values.iter().filter(|v| v.is_finite());
    if finite
        .clone()
        .all(|v| v.fract() == 0.0 && (0.0..10.0).contains(v))
    {
        FieldKind::Mask
    } else if finite.clone().any(|v| *v < 0.0) && finite.clone().any(|v| *v > 0.0) {
        FieldKind::Signed
    } else {
        FieldKind::Sequential
    }
}

/// Fields of a mesh of `n` vertices from a file: every array of an `.npz` with n entries (1-D)
/// or n rows (2-D, one field per column: `vectors` → `vectors_0`, …), or every scalar vertex
/// property of a PLY with n vertices.
pub fn read_fields(path: &Path, n: usize) -> Result<Vec<Field>> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let fields = match ext.as_str() {
        "npz" => {
            let arrays =
                isoscope_spectral::npz::read_arrays(path).map_err(|e| bad(e.to_string()))?;
            let mut out = Vec::new();
            for a in &arrays {
                match a.shape[..] {
                    [m] if m == n => out.push(Field::new(
                        &a.name,
                        a.data.iter().map(|&v| v as f32).collect(),
                    )),
                    [m, k] if m == n => {
                        for j in 0..k {
                            let col = a.column(j).expect("in range");
                            out.push(Field::new(
                                format!("{}_{j}", a.name),
                                col.into_iter().map(|v| v as f32).collect(),
                            ));
                        }
                    }
                    _ => tracing::info!(
                        "{}: array {} of shape {:?} is not per-vertex for {n} vertices; skipped",
                        path.display(),
                        a.name,
                        a.shape
                    ),
                }
            }
            out
        }
        "ply" => {
            let bytes = std::fs::read(path)
                .map_err(|e| bad(format!("{}: cannot read ({e})", path.display())))?;
            let (raw, fields) = isoscope_mesh::io::ply::read_with_fields(&bytes, path)
                .map_err(|e| bad(e.to_string()))?;
            if raw.positions.len() != n {
                return Err(bad(format!(
                    "{}: {} vertices, the mesh has {n}: its fields do not belong to this mesh",
                    path.display(),
                    raw.positions.len()
                )));
            }
            fields
                .into_iter()
                .map(|f| Field::new(f.name, f.values))
                .collect()
        }
        _ => {
            return Err(bad(format!(
                "{}: fields are read from .npz or .ply files",
                path.display()
            )));
        }
    };
    if fields.is_empty() {
        return Err(bad(format!(
            "{}: no per-vertex field for a mesh of {n} vertices",
            path.display()
        )));
    }
    Ok(fields)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_ranges_and_histogram() {
        let mask = Field::new("m", vec![0.0, 1.0, 1.0, 0.0]);
        assert_eq!(mask.kind, FieldKind::Mask);
        let phi = Field::new("phi", vec![-0.5, 0.25, 0.1]);
        assert_eq!(phi.kind, FieldKind::Signed);
        assert_eq!(phi.default_range(), (-0.5, 0.5));
        let d = Field::new("d", vec![0.0, 0.5, 2.5, f32::INFINITY]);
        assert_eq!(d.kind, FieldKind::Sequential);
        assert_eq!(d.default_range(), (0.0, 2.5));
        assert_eq!(d.histogram((0.0, 2.5), 5), vec![1, 1, 0, 0, 1]);
    }
}
