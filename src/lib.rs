//! isoscope: spectral shape analysis of triangle meshes from all-pairs geodesic distances.
//!
//! This crate is the pipeline every front end calls (the CLI, the viewer, the Python package):
//! a [`Shape`] holds a mesh and computes its distances ([`distances`], on the engine of
//! [`DistanceOptions`]) and spectrum on first need; the analyses ([`symmetry`], [`correspond`],
//! [`stable`], [`evaluate`]) take shapes. The stage crates are re-exported for what lies below.

pub mod analyses;
pub mod budget;
pub mod cache;
pub mod distances;
pub mod engine;
pub mod error;
pub mod multires;
pub mod shape;

pub use isoscope_analysis as analysis;
pub use isoscope_geodesic as geodesic;
pub use isoscope_gpu as gpu;
pub use isoscope_mesh as mesh;
pub use isoscope_spectral as spectral;

pub use analyses::{
    DIRECT_EVALUATION_LIMIT, EVALUATION_POINTS, Evaluation, Truth, correspond, correspond_detailed,
    evaluate, evaluate_by_rows, stable, symmetry, validate_stable,
};
pub use budget::check_analysis;
pub use distances::{Sources, all_pairs, distance_rows};
pub use engine::{Backend, DistanceEngine, DistanceOptions, GpuKernelChoice, hardware_gpu_present};
pub use error::{Error, Result};
pub use isoscope_analysis::{
    AnalysisError, CancelOnly, Control, Correspondence, CorrespondenceOptions, LiftOptions,
    MultiresolutionOptions, SearchOptions, StableOptions, StableRegions, StableValidation,
    SymmetryMap, SymmetryOptions, Unattended,
};
pub use multires::Multiresolution;
pub use shape::{DEFAULT_K, Distances, MatrixStorage, SelfMap, Shape, spectrum_of};
