//! The isoscope desktop viewer: meshes with per-vertex fields through colormaps (a 3D view drawn
//! with wgpu into a texture shown by egui), live geodesics from a click, and panels for the
//! spectrum of D_g, the symmetry map, the correspondence of two shapes and their stable regions.
//! Long computations run in background jobs with progress and cancellation.

pub mod app;
pub mod args;
pub mod colorbar;
pub mod compute;
pub mod file_dialog;
pub mod geodesics;
pub mod jobs;
pub mod panels;
pub mod shape;
pub mod transfer;
pub mod view3d;

pub use app::{Panel, ViewerApp};
pub use args::Args;
