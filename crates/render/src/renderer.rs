//! The render pipelines (surface and wireframe, from `shaders/mesh.wgsl`), the per-draw style
//! and the pass that draws a list of mesh instances into a [`RenderTarget`].

use std::collections::HashMap;

use glam::Mat4;

use crate::camera::OrbitCamera;
use crate::colormap::Colormap;
use crate::gpu_mesh::{GpuMesh, VertexPn};
use crate::target::{COLOR_FORMAT, DEPTH_FORMAT, RenderTarget};

/// WGSL source of the mesh shaders.
pub const MESH_WGSL: &str = include_str!("../../../shaders/mesh.wgsl");

/// What colours the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorMode {
    /// The per-vertex scalar through the colormap.
    #[default]
    Scalar,
    /// The per-vertex colours.
    VertexColor,
    /// One plain colour.
    Plain,
}

/// How one mesh instance is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Style {
    /// Scalar, vertex colour or plain.
    pub mode: ColorMode,
    /// The colormap of a scalar.
    pub colormap: Colormap,
    /// Scalar values at the bottom and top of the colormap.
    pub range: (f32, f32),
    /// Isolines across the range (none when `None`).
    pub isolines: Option<u32>,
    /// Flat (per-face) instead of smooth shading.
    pub flat: bool,
    /// Draw the edges over the surface.
    pub wireframe: bool,
    /// Plain surface colour (linear RGB).
    pub base: [f32; 3],
}

impl Default for Style {
    fn default() -> Self {
        Style {
            mode: ColorMode::Scalar,
            colormap: Colormap::Viridis,
            range: (0.0, 1.0),
            isolines: None,
            flat: false,
            wireframe: false,
            base: [0.75, 0.75, 0.72],
        }
    }
}

/// One mesh to draw with a model transform and a style.
#[derive(Debug, Clone, Copy)]
pub struct Instance<'a> {
    /// The mesh.
    pub mesh: &'a GpuMesh,
    /// Model → world transform.
    pub model: Mat4,
    /// How to draw it.
    pub style: Style,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    view_proj: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    eye: [f32; 4],
    range: [f32; 4],
    flags: [u32; 4],
    base: [f32; 4],
    wire: [f32; 4],
}

/// Pipelines, colormap tables and per-draw uniform buffers.
#[derive(Debug)]
pub struct MeshRenderer {
    surface: wgpu::RenderPipeline,
    wire: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    luts: HashMap<Colormap, wgpu::TextureView>,
    uniforms: Vec<wgpu::Buffer>,
    samples: u32,
}

/// The MSAA sample count to use on `adapter`: 4 where the colour and depth formats allow it,
/// 1 when `ISOSCOPE_NO_MSAA` is set.
pub fn supported_samples(adapter: &wgpu::Adapter) -> u32 {
    if std::env::var_os("ISOSCOPE_NO_MSAA").is_some() {
        return 1;
    }
    let ok = |f: wgpu::TextureFormat| {
        adapter
            .get_texture_format_features(f)
            .flags
            .sample_count_supported(4)
    };
    if ok(COLOR_FORMAT) && ok(DEPTH_FORMAT) {
        4
    } else {
        1
    }
}

impl MeshRenderer {
    /// Builds the pipelines for targets with `samples` samples per pixel (1 or 4).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, samples: u32) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(MESH_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("mesh uniforms"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("mesh"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<VertexPn>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![2 => Float32],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: 4,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![3 => Unorm8x4],
            }),
        ];
        let pipeline = |label: &str, fs: &str, topology, bias: wgpu::DepthBiasState, compare| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &buffers,
                },
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(compare),
                    stencil: Default::default(),
                    bias,
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    ..Default::default()
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        // The surface is pushed back a little so that the edges drawn over it win the depth test.
        let surface = pipeline(
            "mesh surface",
            "fs_main",
            wgpu::PrimitiveTopology::TriangleList,
            wgpu::DepthBiasState {
                constant: 2,
                slope_scale: 1.5,
                clamp: 0.0,
            },
            wgpu::CompareFunction::Less,
        );
        let wire = pipeline(
            "mesh wireframe",
            "fs_wire",
            wgpu::PrimitiveTopology::LineList,
            wgpu::DepthBiasState::default(),
            wgpu::CompareFunction::LessEqual,
        );
        let luts = Colormap::ALL
            .into_iter()
            .map(|c| (c, lut_texture(device, queue, c)))
            .collect();
        MeshRenderer {
            surface,
            wire,
            layout,
            luts,
            uniforms: Vec::new(),
            samples,
        }
    }

    /// Samples per pixel of the targets this renderer draws into.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// [`MeshRenderer::render`] in a command buffer of its own, submitted.
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target: &RenderTarget,
        camera: &OrbitCamera,
        instances: &[Instance<'_>],
    ) {
        let mut encoder = device.create_command_encoder(&Default::default());
        self.render(device, queue, &mut encoder, target, camera, instances);
        queue.submit([encoder.finish()]);
    }

    /// Records a pass that clears `target` and draws `instances` seen by `camera`.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        camera: &OrbitCamera,
        instances: &[Instance<'_>],
    ) {
        let (w, h) = target.size();
        let view_proj = camera.view_projection(w as f32 / h.max(1) as f32);
        let eye = camera.eye();
        while self.uniforms.len() < instances.len() {
            self.uniforms
                .push(device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("mesh uniforms"),
                    size: std::mem::size_of::<Uniforms>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }));
        }
        let groups: Vec<wgpu::BindGroup> = instances
            .iter()
            .zip(&self.uniforms)
            .map(|(inst, buffer)| {
                let s = &inst.style;
                let mode = match (s.mode, s.colormap.is_categorical()) {
                    (ColorMode::Scalar, false) => 0,
                    (ColorMode::Scalar, true) => 1,
                    (ColorMode::VertexColor, _) => 2,
                    (ColorMode::Plain, _) => 3,
                };
                let u = Uniforms {
                    view_proj: view_proj.to_cols_array_2d(),
                    model: inst.model.to_cols_array_2d(),
                    eye: eye.extend(1.0).to_array(),
                    range: [
                        s.range.0,
                        s.range.1,
                        s.isolines.unwrap_or(0) as f32,
                        if s.isolines.is_some_and(|k| k > 0) {
                            1.0
                        } else {
                            0.0
                        },
                    ],
                    flags: [mode, s.flat as u32, 0, 0],
                    base: [s.base[0], s.base[1], s.base[2], 1.0],
                    wire: [0.05, 0.05, 0.06, 0.55],
                };
                queue.write_buffer(buffer, 0, bytemuck::bytes_of(&u));
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("mesh draw"),
                    layout: &self.layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: buffer.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&self.luts[&s.colormap]),
                        },
                    ],
                })
            })
            .collect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("meshes"),
            color_attachments: &[Some(target.color_attachment())],
            depth_stencil_attachment: Some(target.depth_attachment()),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        for (inst, group) in instances.iter().zip(&groups) {
            let m = inst.mesh;
            pass.set_bind_group(0, group, &[]);
            pass.set_vertex_buffer(0, m.vertices.slice(..));
            pass.set_vertex_buffer(1, m.scalars.slice(..));
            pass.set_vertex_buffer(2, m.colors.slice(..));
            pass.set_pipeline(&self.surface);
            pass.set_index_buffer(m.triangles.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.triangle_indices, 0, 0..1);
            if inst.style.wireframe {
                pass.set_pipeline(&self.wire);
                pass.set_index_buffer(m.edges.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..m.edge_indices, 0, 0..1);
            }
        }
    }
}

/// A 256×1 RGBA8 (sRGB) texture holding `colormap`'s table.
fn lut_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    colormap: Colormap,
) -> wgpu::TextureView {
    use wgpu::util::DeviceExt;
    let lut = colormap.lut();
    let texture = device.create_texture_with_data(
        queue,
        &wgpu::TextureDescriptor {
            label: Some("colormap"),
            size: wgpu::Extent3d {
                width: 256,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&lut),
    );
    texture.create_view(&Default::default())
}
