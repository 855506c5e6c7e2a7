//! Rendering without a window (for `isoscope render` and tests): a device of its own, one
//! call from meshes and styles to RGBA pixels or a PNG file.

use std::path::Path;

use crate::camera::OrbitCamera;
use crate::gpu_mesh::GpuMesh;
use crate::renderer::{Instance, MeshRenderer, Style};
use crate::target::RenderTarget;
use crate::{RenderError, image};

/// A device, queue and renderer for offscreen rendering.
#[derive(Debug)]
pub struct Headless {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's description.
    pub adapter: wgpu::AdapterInfo,
    /// The pipelines.
    pub renderer: MeshRenderer,
}

impl Headless {
    /// Opens the first Vulkan adapter (a real GPU first, lavapipe otherwise); 4× MSAA where
    /// supported, unless `ISOSCOPE_NO_MSAA` is set.
    pub fn new() -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends: wgpu::Backends::VULKAN,
            ..wgpu::InstanceDescriptor::new_without_display_handle()
        });
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isoscope render"),
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let renderer = MeshRenderer::new(
            &device,
            &queue,
            crate::renderer::supported_samples(&adapter),
        );
        Ok(Headless {
            device,
            queue,
            adapter: adapter.get_info(),
            renderer,
        })
    }

    /// Draws `instances` from `camera` into a `size` image: RGBA8 sRGB, top row first.
    pub fn render_rgba(
        &mut self,
        camera: &OrbitCamera,
        instances: &[Instance<'_>],
        size: (u32, u32),
    ) -> Result<Vec<u8>, RenderError> {
        let target = RenderTarget::new(&self.device, size, self.renderer.samples());
        self.renderer
            .draw(&self.device, &self.queue, &target, camera, instances);
        target.read_rgba(&self.device, &self.queue)
    }

    /// Draws one mesh (placed by `model`, e.g. [`crate::layout::z_up_to_y_up`]) with `scalars`
    /// (or none) in `style`, framed by a fitted camera, to `path`.
    pub fn render_png(
        &mut self,
        mesh: &isoscope_mesh::TriMesh,
        model: glam::Mat4,
        scalars: Option<&[f32]>,
        style: Style,
        size: (u32, u32),
        path: &Path,
    ) -> Result<Vec<u8>, RenderError> {
        let gpu = GpuMesh::new(&self.device, mesh);
        if let Some(s) = scalars {
            gpu.set_scalars(&self.queue, s)?;
        }
        let points = mesh
            .positions
            .iter()
            .map(|p| model.transform_point3(crate::gpu_mesh::to_vec3(*p)));
        let camera = crate::layout::framing(
            crate::layout::transformed_bounds(glam::Mat4::IDENTITY, points.clone()),
            points,
        );
        let rgba = self.render_rgba(
            &camera,
            &[Instance {
                mesh: &gpu,
                model,
                style,
            }],
            size,
        )?;
        image::write_png(path, size.0, size.1, &rgba)?;
        Ok(rgba)
    }
}
