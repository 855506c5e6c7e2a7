//! Mesh rendering shared by the viewer and `isoscope render`: an [`OrbitCamera`], colormaps,
//! meshes on the GPU with per-vertex scalars and colours, the WGSL render pipelines
//! (`shaders/mesh.wgsl`), an offscreen [`RenderTarget`] with depth and MSAA, ray picking, PNG,
//! and per-vertex [`Field`]s (kinds, default colormaps and ranges, reading from `.npz`/PLY).

mod camera;
mod colormap;
mod field;
mod gpu_mesh;
mod headless;
pub mod image;
pub mod layout;
pub mod pick;
pub mod renderer;
mod target;
#[cfg(feature = "testing")]
pub mod testing;

pub use camera::OrbitCamera;
pub use colormap::Colormap;
pub use field::{Field, FieldKind, read_fields};
pub use gpu_mesh::GpuMesh;
pub use headless::Headless;
pub use pick::{Hit, pick};
pub use renderer::{ColorMode, Instance, MeshRenderer, Style, supported_samples};
pub use target::RenderTarget;

/// What can go wrong drawing or saving a view.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// A field does not have one value per vertex.
    #[error("a field of {values} values on a mesh of {vertices} vertices")]
    FieldLength {
        /// Values given.
        values: usize,
        /// Vertices of the mesh.
        vertices: usize,
    },
    /// No adapter to render with.
    #[error("no GPU adapter to render with: {0}")]
    NoAdapter(String),
    /// Reading the image back failed.
    #[error("reading the rendered image back: {0}")]
    Readback(String),
    /// A field file is unreadable or does not fit the mesh.
    #[error("{0}")]
    Field(String),
    /// Writing the image failed.
    #[error("writing the image: {0}")]
    Image(String),
}
