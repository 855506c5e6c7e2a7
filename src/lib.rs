//! isoscope: spectral shape analysis of triangle meshes from all-pairs geodesic distances.
//!
//! This facade re-exports the stage crates; its `tests/` hold the cross-crate integration tests.

pub use isoscope_geodesic as geodesic;
pub use isoscope_gpu as gpu;
pub use isoscope_mesh as mesh;
pub use isoscope_spectral as spectral;
