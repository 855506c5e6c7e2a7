//! What isoscope does with the spectrum of D_g: spectral embeddings ([`embedding`]), nearest
//! neighbours in them ([`nearest`]), the intrinsic self-symmetry map ([`symmetry`]), correspondence between shapes
//! (`correspondence`, refined by `refine` and [`distance_refine`], mirror images told apart by
//! `orientation`, bare parts of the target filled by [`coverage`]), stable regions ([`stable`]) and the evaluation of
//! maps against ground truth (`evaluate`).

// Embedding loops index several parallel arrays by coordinate.
#![allow(clippy::needless_range_loop)]

pub mod balance;
pub mod ball_area;
mod ball_tree;
pub mod bulge;
mod control;
mod correspondence;
pub mod coverage;
pub mod distance_refine;
mod distortion;
pub mod embedding;
mod error;
mod evaluate;
mod kd_tree;
mod least_squares;
mod lift;
mod local_refine;
mod mirror;
pub mod nearest;
mod nearest_kernel;
pub mod neighbourhood;
mod options;
mod orientation;
mod refine;
pub mod stable;
mod stages;
pub mod symmetry;
mod turn;
pub mod zoomout;

pub use balance::{BalanceOptions, refine_balanced};
pub use ball_area::{BallAreas, BallWeights};
pub use bulge::Bulges;
pub use control::{CancelOnly, Cancelled, Control, Unattended};
pub use correspondence::{Correspondence, Shape, correspond, correspond_with, laplace_basis_in};
pub use coverage::{CoverageOptions, fill_uncovered};
pub use distance_refine::{DistanceRefineOptions, refine_by_distances};
pub use embedding::Embedding;
pub use error::{AnalysisError, check_ids};
pub use evaluate::{MapError, map_error, map_error_at, roc_auc, summarise_errors};
pub use lift::{LiftOptions, Lifted, MultiresolutionOptions, refine_by_rows};
pub use local_refine::{LocalRefineOptions, refine_locally};
pub use options::{CorrespondenceOptions, SymmetryOptions};
pub use orientation::Orientation;
pub use refine::SearchOptions;
pub use stable::{
    StableOptions, StableRegions, StableValidation, displacement_epsilon, local_distortion,
    stability_under_map, stable_regions, validate as validate_stable,
};
pub use stages::Stages;
pub use symmetry::{SymmetryMap, symmetry_map, symmetry_map_with};
pub use zoomout::{ZoomOutOptions, zoomout};
