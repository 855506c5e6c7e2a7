//! Geodesic distances on triangle meshes: the Fast Iterative Method for many sources at once
//! (`fim`, with its triangle [`local_solver`] and obtuse-corner `unfold`ing; the same stencils in
//! fast-marching order in `fast_march`), Dijkstra on the
//! edge graph (`dijkstra`), and distance matrices (`matrix`, [`npy`], memory-mapped `mapped`).
//!
//! Not here: the GPU engine (`isoscope-gpu`), spectra, analysis.

// Lane loops index several parallel arrays by lane; iterator chains would hide that.
#![allow(clippy::needless_range_loop)]

mod accuracy;
mod dijkstra;
mod error;
mod fast_march;
mod fim;
mod lane_march;
pub mod local_solver;
mod mapped;
mod matrix;
pub mod npy;
mod sampling;
mod trial_heap;
mod unfold;

pub use accuracy::{ErrorStats, Reference, read_reference, relative_errors};
pub use dijkstra::dijkstra_rows;
pub use error::{GeodesicError, Result};
pub use fim::{FimOptions, FimSolver, FimStats, LANES, LocalSolver, StencilTables};
pub use lane_march::SweepPlan;
pub use mapped::MappedMatrix;
pub use matrix::{
    Asymmetry, DistanceMatrix, address_space_room, check_fits, check_job, matrix_bytes, memory_room,
};
pub use sampling::{geodesic_fps, geodesic_fps_rows};
