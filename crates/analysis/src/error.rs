//! The analyses' error: inputs that disagree (sizes, ids out of range, non-finite values) and a
//! cancelled run.

use crate::control::Cancelled;

/// Why an analysis did not return a result.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AnalysisError {
    /// The caller asked it to stop ([`crate::Control`]).
    #[error("analysis cancelled")]
    Cancelled,
    /// Its inputs do not fit together or are out of range; the message says which and how.
    #[error("{0}")]
    Input(String),
}

impl From<Cancelled> for AnalysisError {
    fn from(_: Cancelled) -> Self {
        AnalysisError::Cancelled
    }
}

/// Err unless `d` holds n² entries for the spectrum's n and the surface (if any) has n vertices;
/// `side` names the shape ("X", "Y", "the shape").
pub(crate) fn check_inputs(
    side: &str,
    d: &[f32],
    spectrum: &isoscope_spectral::Spectrum,
    surface: Option<&isoscope_mesh::TriMesh>,
    area: Option<f64>,
) -> Result<(), AnalysisError> {
    let n = spectrum.n;
    if n == 0 {
        return Err(AnalysisError::Input(format!("{side}: an empty shape")));
    }
    if d.len() != n * n {
        return Err(AnalysisError::Input(format!(
            "{side}: {} distances where a spectrum of order {n} needs {n}×{n} = {}",
            d.len(),
            n * n
        )));
    }
    if spectrum.vectors.len() != n * spectrum.values.len() || spectrum.values.is_empty() {
        return Err(AnalysisError::Input(format!(
            "{side}: {} eigenvector entries for {} eigenvalues of order {n}",
            spectrum.vectors.len(),
            spectrum.values.len()
        )));
    }
    if let Some(m) = surface
        && m.vertex_count() != n
    {
        return Err(AnalysisError::Input(format!(
            "{side}: a mesh of {} vertices with distances of order {n}",
            m.vertex_count()
        )));
    }
    if let Some(a) = area
        && !(a.is_finite() && a > 0.0)
    {
        return Err(AnalysisError::Input(format!("{side}: surface area {a}")));
    }
    Ok(())
}

/// Err unless every id in `ids` is below `n`; `what` names the list.
pub fn check_ids(what: &str, ids: &[u32], n: usize) -> Result<(), AnalysisError> {
    match ids.iter().enumerate().find(|(_, v)| **v as usize >= n) {
        Some((i, &v)) => Err(AnalysisError::Input(format!(
            "{what}: entry {i} is vertex {v}, out of range (0..{n})"
        ))),
        None => Ok(()),
    }
}
