//! The memory of a whole analysis, checked before any of it starts: every distance matrix it will
//! compute, and the spectra and working set of the analyses on top.

use isoscope_geodesic::{check_job, matrix_bytes, memory_room};

use isoscope_analysis::MultiresolutionOptions;

use crate::error::Result;
use crate::shape::Shape;

/// Bytes an analysis holds per vertex of each shape besides the distance matrices: spectra,
/// ball areas, neighbourhoods and anchor rows (m × n for m up to 1,024), embeddings and maps. An
/// upper bound: a 5k ↔ 5k correspondence peaks at 270–290 MB, of which 200 MB are the matrices
/// (about 8 KiB per vertex beyond them, the program itself included).
pub const WORKING_BYTES_PER_VERTEX: u64 = 16 << 10;

/// Refuses `job` on `shapes` (a shape given twice counts once) when the distance matrices not yet
/// held plus the working set would not fit in the memory free now; the error lists the parts and
/// the vertex count at which the same job would fit.
pub fn check_analysis(job: &str, shapes: &[&Shape]) -> Result<()> {
    check_analysis_advising(job, shapes, true)
}

/// [`check_analysis`], the advice naming the multi-resolution path only where `can_lift` (the
/// job has one).
pub(crate) fn check_analysis_advising(job: &str, shapes: &[&Shape], can_lift: bool) -> Result<()> {
    let mut distinct: Vec<&Shape> = Vec::new();
    for &s in shapes {
        if !distinct.iter().any(|d| std::ptr::eq(*d, s)) {
            distinct.push(s);
        }
    }
    let mut parts = Vec::new();
    let mut computed = 0u64;
    for s in &distinct {
        let n = s.vertex_count();
        if s.distances_if_known().is_none() {
            computed += 1;
            parts.push((format!("D_g of {} ({n}²)", s.name), matrix_bytes(n, n)));
        }
    }
    let vertices: u64 = distinct.iter().map(|s| s.vertex_count() as u64).sum();
    parts.push((
        "spectra and working set".to_string(),
        vertices * WORKING_BYTES_PER_VERTEX,
    ));
    let shapes = distinct.len() as u64;
    let fits = memory_room().map(|(room, _)| fitting_vertices(room, computed, shapes));
    let lift = if can_lift {
        ", or let the analysis run on decimations and lift the map to every vertex \
         (`--multires-above N`, default 6000)"
    } else {
        ""
    };
    let advice = match fits {
        Some(v) => format!(
            "decimate the meshes to about {v} vertices (`isoscope decimate MESH --vertices {v} \
             --independent -o DIR`){lift}"
        ),
        None => format!("decimate the meshes (`isoscope decimate`){lift}"),
    };
    Ok(check_job(job, &parts, &advice)?)
}

/// Refuses a multi-resolution `job` on `shapes` ([`crate::multires`]) that would not fit: per
/// shape analysed as it is, its matrix (unless held) and working set; per decimated shape, the
/// decimation's matrix and working set; the anchor rows (m × n for X, twice for Y: the rows
/// and their per-vertex copy), Y's candidate lists and the full-resolution maps and labels.
pub fn check_multires(
    job: &str,
    shapes: &[&Shape],
    options: &MultiresolutionOptions,
) -> Result<()> {
    let mut parts = Vec::new();
    let same = shapes.len() == 2 && std::ptr::eq(shapes[0], shapes[1]);
    let shapes = if same { &shapes[..1] } else { shapes };
    let m = options.lift.anchors.max(1) as u64;
    for (i, s) in shapes.iter().enumerate() {
        let n = s.vertex_count();
        let analysed = if options.decimates(n) {
            options.vertices.min(n)
        } else {
            n
        };
        if options.decimates(n) || s.distances_if_known().is_none() {
            let what = if options.decimates(n) {
                format!("D_g of the decimation of {} ({analysed}²)", s.name)
            } else {
                format!("D_g of {} ({n}²)", s.name)
            };
            parts.push((what, matrix_bytes(analysed, analysed)));
        }
        parts.push((
            format!("working set of the analysis of {}", s.name),
            analysed as u64 * WORKING_BYTES_PER_VERTEX,
        ));
        // X: its rows; Y (the last shape, or the only one of a symmetry map): rows twice, and
        // candidates.
        let target = i + 1 == shapes.len();
        let copies = if target { 2 } else { 1 } + u64::from(same || shapes.len() == 1);
        parts.push((
            format!("anchor rows on {} ({m} × {n}, {copies}×)", s.name),
            copies * m * n as u64 * 4,
        ));
        if target {
            parts.push((
                format!("candidate lists on {}", s.name),
                options.lift.candidates.max(1) as u64 * n as u64 * 4,
            ));
        }
        parts.push((
            format!("maps and labels of {}", s.name),
            n as u64 * LIFT_BYTES_PER_VERTEX,
        ));
    }
    Ok(check_job(
        job,
        &parts,
        "use fewer anchors (`\"multiresolution\": {\"lift\": {\"anchors\": …}}` in --config) or a \
         smaller decimation (`--coarse-vertices`)",
    )?)
}

/// Bytes per full-resolution vertex of a lift besides its rows: maps, labels, nearest anchors
/// and their distances (32 each), the stability field.
const LIFT_BYTES_PER_VERTEX: u64 = 512;

/// The largest vertex count per shape at which `computed` matrices and `shapes` working sets fit
/// in `room` bytes.
fn fitting_vertices(room: u64, computed: u64, shapes: u64) -> u64 {
    let fits = |n: u64| computed * n * n * 4 + shapes * n * WORKING_BYTES_PER_VERTEX <= room;
    let (mut lo, mut hi) = (0u64, 1u64 << 24);
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if fits(mid) { lo = mid } else { hi = mid - 1 }
    }
    // A round figure below the limit.
    if lo >= 1000 { lo / 500 * 500 } else { lo }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_advice_fits_the_room() {
        let room = 4u64 << 30;
        let n = fitting_vertices(room, 2, 2);
        assert!(2 * n * n * 4 + 2 * n * WORKING_BYTES_PER_VERTEX <= room);
        assert!(n > 20_000 && n < 24_000, "{n}");
        // Matrices held already: only the working sets count.
        assert_eq!(fitting_vertices(room, 0, 2), 131_000);
    }
}
