//! The GPU engine of isoscope: all-pairs (or many-source) geodesic distances by the Fast
//! Iterative Method in WGSL compute shaders through wgpu on any Vulkan device — a real GPU, or
//! Mesa's lavapipe in CI — with the device set up in one place (`device`), the batching and
//! streaming driver in [`fim`] and three kernels: `jacobi` (`shaders/fim.wgsl`, parallel over
//! the whole batch), `lanes` (`shaders/fim_lanes.wgsl`, a subgroup per 8 sources running the
//! active-list algorithm) and `sweep` (`shaders/fim_sweep.wgsl`, a subgroup per 8 nearby
//! sources sweeping in their fast-marching order). It solves the CPU engine's discrete problem
//! (`isoscope_geodesic::FimSolver`'s
//! stencils, local solver and tolerances), so the two agree to the convergence tolerance.

mod buffers;
mod device;
mod error;
pub mod fim;
mod group_kernel;
mod grouping;
mod jacobi;
mod lanes;
mod sweep;
#[cfg(feature = "testing")]
pub mod testing;

pub use device::{AdapterChoice, GpuContext};
pub use error::{GpuError, Result};
pub use fim::{GpuFim, GpuFimOptions, GpuKernel, GpuStats, batch_size};
