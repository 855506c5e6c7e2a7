//! The subcommands, one module each.

pub mod benchmark;
pub mod convert;
pub mod correspond;
pub mod decimate;
pub mod demo;
pub mod distances;
pub mod info;
pub mod render;
pub mod reproduce;
pub mod shapes;
pub mod spectrum;
pub mod stable;
pub mod symmetry;
pub mod view;

use isoscope_mesh::MeshError;

/// What every command may need from the global flags.
pub struct Context {
    /// No progress bars.
    pub quiet: bool,
}

/// Usage and bad-input errors exit with 2, everything else with 1.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for cause in e.chain() {
        if let Some(m) = cause.downcast_ref::<MeshError>() {
            return if m.is_bad_input() { 2 } else { 1 };
        }
        if cause.downcast_ref::<UsageError>().is_some() {
            return 2;
        }
        if let Some(isoscope_render::RenderError::Field(_)) = cause.downcast_ref() {
            return 2;
        }
        if let Some(g) = cause.downcast_ref::<isoscope_geodesic::GeodesicError>() {
            return match g {
                isoscope_geodesic::GeodesicError::Io { .. } => 1,
                _ => 2,
            };
        }
    }
    1
}

/// A bad argument combination found after parsing.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

/// Writes vertex ids, one per line, atomically (kept-id lists, symmetry maps).
pub fn write_id_list(path: &std::path::Path, ids: &[u32]) -> Result<(), isoscope_mesh::MeshError> {
    isoscope_mesh::io::atomic_write(path, |w| {
        for id in ids {
            writeln!(w, "{id}")?;
        }
        Ok(())
    })
}

/// The sign search of `symmetry` and `correspond` (the analysis crate's `SearchOptions`).
#[derive(clap::Args, Debug, Clone)]
pub struct SearchArgs {
    /// Eigenvectors of the sign search (k0 ≤ 20 in the paper).
    #[arg(long, default_value_t = 10)]
    pub k0: usize,
    /// Eigenvectors taking both signs in the search (2^free sign patterns).
    #[arg(long, default_value_t = 8)]
    pub free: usize,
    /// Sign patterns given a first refinement round [default: 16].
    #[arg(long)]
    pub candidates: Option<usize>,
    /// The best of those refined to the end, the least distorted result winning [default: 2
    /// for `correspond`, with the meshes one more (the best by score plus the orientation's
    /// indecision), 8 for `symmetry`].
    #[arg(long)]
    pub finalists: Option<usize>,
    /// Anchors of the correspondence's final refinement by geodesic distances (0: none;
    /// symmetry maps do without it).
    #[arg(long, default_value_t = 64)]
    pub anchors: usize,
    /// Anchors of the last, local refinement (each vertex to the nearby vertex whose distances
    /// to its nearest anchors' images match best; 0: none).
    #[arg(long, default_value_t = 512)]
    pub local_anchors: usize,
    /// Let the vertices' geodesic ball areas (local geometry from D_g) score and guide a
    /// correspondence or symmetry map beside the distortion (`false`: distances and spectrum
    /// alone).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    pub ball_areas: bool,
    /// Use the meshes' orientation to tell a map from its mirror image: a correspondence keeps
    /// it, a symmetry map reverses it [default: true for `correspond`, false for `symmetry`].
    #[arg(long)]
    pub orientation: Option<bool>,
}

impl SearchArgs {
    /// The analysis options over the command's defaults `base`; refuses more than 12 free
    /// eigenvectors (4096 sign patterns).
    pub fn options(
        &self,
        base: isoscope_analysis::SearchOptions,
    ) -> Result<isoscope_analysis::SearchOptions, UsageError> {
        if self.free > 12 {
            return Err(UsageError(format!(
                "--free {}: at most 12 (4096 sign patterns)",
                self.free
            )));
        }
        Ok(isoscope_analysis::SearchOptions {
            k0: self.k0,
            free: self.free,
            candidates: self.candidates.unwrap_or(base.candidates),
            finalists: self.finalists.unwrap_or(base.finalists),
            orientation: self.orientation.unwrap_or(base.orientation),
            distances: isoscope_analysis::DistanceRefineOptions {
                anchors: self.anchors,
                ..base.distances
            },
            local: isoscope_analysis::LocalRefineOptions {
                anchors: self.local_anchors,
                ..base.local
            },
            balls: if self.ball_areas {
                base.balls
            } else {
                isoscope_analysis::BallWeights::OFF
            },
            ..base
        })
    }
}

/// Repair options shared by the commands that load meshes.
#[derive(clap::Args, Debug, Clone)]
pub struct RepairArgs {
    /// Make face orientation consistent (and closed components face outward).
    #[arg(long)]
    pub fix_orientation: bool,
    /// Keep only the largest connected component.
    #[arg(long)]
    pub largest_component: bool,
}

impl RepairArgs {
    /// The mesh crate's options.
    pub fn options(&self) -> isoscope_mesh::RepairOptions {
        isoscope_mesh::RepairOptions {
            fix_orientation: self.fix_orientation,
            largest_component: self.largest_component,
            ..Default::default()
        }
    }
}
