//! The spectrum of a geodesic distance matrix: the top-k eigenpairs of D_g (or D∘D, or the
//! classical-MDS kernel) by largest |eigenvalue| ([`eigen`]), computed by block Lanczos (faer's
//! Krylov–Schur solver where its basis runs out) on an operator that reads the f32 matrix in
//! place (`operator`), or approximated from
//! landmark rows ([`nystrom`]); written as `.npz` ([`npz`]). Beside D_g, the mesh's own
//! Laplace–Beltrami eigenbasis ([`laplace_beltrami`]), where maps are refined last.

mod block_lanczos;
pub mod eigen;
mod error;
pub mod laplace_beltrami;
pub mod npz;
pub mod nystrom;
mod operator;
mod symmetric_op;

pub use eigen::{Solver, Spectrum, top_k, top_k_using};
pub use error::{Result, SpectralError};
pub use laplace_beltrami::{LaplaceBeltrami, laplace_beltrami, laplace_beltrami_using};
pub use nystrom::{nystrom, subspace_cosines};
pub use operator::{DistanceOperator, Kernel, Traversal};
