//! The 3D view: the meshes drawn with the render crate's pipelines into an offscreen texture with
//! a depth buffer (on the UI's own wgpu device), shown as an image in the UI, with orbit / pan /
//! zoom / reset, picking, and markers and lines painted over it.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};
use glam::{Mat4, Vec3};
use isoscope_render::{ColorMode, Instance, MeshRenderer, OrbitCamera, RenderTarget, Style};

use crate::shape::{Coloring, Shape};

/// Display options shared by all shapes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DisplayOptions {
    /// Draw the edges.
    pub wireframe: bool,
    /// Flat shading.
    pub flat: bool,
    /// Isolines across the colour range (0: none).
    pub isolines: u32,
}

/// A marked vertex (picked point, symmetric partner, corresponding point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Which shape.
    pub shape: usize,
    /// Which vertex.
    pub vertex: u32,
    /// Colour of the dot.
    pub color: Color32,
}

/// The GPU side of the view: pipelines, the target texture and its id in egui.
pub struct ViewRenderer {
    renderer: MeshRenderer,
    capture_renderer: Option<MeshRenderer>,
    target: Option<RenderTarget>,
    texture: Option<egui::TextureId>,
}

/// What happened in the view this frame.
#[derive(Debug, Clone, Copy, Default)]
pub struct ViewEvents {
    /// A click hit (shape, vertex); `shift` held.
    pub picked: Option<(usize, u32, bool)>,
}

impl ViewRenderer {
    /// Pipelines for the UI's device. On a software adapter the interactive view skips MSAA
    /// (it costs lavapipe a third of the frame); screenshots always get it where supported.
    pub fn new(rs: &egui_wgpu::RenderState) -> Self {
        let software = rs.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let samples = if software {
            1
        } else {
            isoscope_render::supported_samples(&rs.adapter)
        };
        ViewRenderer {
            renderer: MeshRenderer::new(&rs.device, &rs.queue, samples),
            capture_renderer: None,
            target: None,
            texture: None,
        }
    }

    /// Uploads stale fields, draws the shapes at `size` pixels and returns the texture to show.
    pub fn draw(
        &mut self,
        rs: &egui_wgpu::RenderState,
        shapes: &mut [Shape],
        models: &[Mat4],
        camera: &OrbitCamera,
        options: DisplayOptions,
        size: (u32, u32),
    ) -> egui::TextureId {
        sync_gpu(&rs.device, &rs.queue, shapes);
        if self.target.as_ref().is_none_or(|t| t.size() != size) {
            let target = RenderTarget::new(&rs.device, size, self.renderer.samples());
            let mut r = rs.renderer.write();
            match self.texture {
                Some(id) => r.update_egui_texture_from_wgpu_texture(
                    &rs.device,
                    target.color_view(),
                    wgpu::FilterMode::Linear,
                    id,
                ),
                None => {
                    self.texture = Some(r.register_native_texture(
                        &rs.device,
                        target.color_view(),
                        wgpu::FilterMode::Linear,
                    ))
                }
            }
            self.target = Some(target);
        }
        let target = self.target.as_ref().expect("just made");
        let instances = instances(shapes, models, options);
        self.renderer
            .draw(&rs.device, &rs.queue, target, camera, &instances);
        self.texture.expect("registered")
    }

    /// Renders the same view offscreen at `size` and returns its RGBA pixels (for screenshots).
    pub fn capture(
        &mut self,
        rs: &egui_wgpu::RenderState,
        shapes: &mut [Shape],
        models: &[Mat4],
        camera: &OrbitCamera,
        options: DisplayOptions,
        size: (u32, u32),
    ) -> anyhow::Result<Vec<u8>> {
        sync_gpu(&rs.device, &rs.queue, shapes);
        let renderer = self.capture_renderer.get_or_insert_with(|| {
            let samples = isoscope_render::supported_samples(&rs.adapter);
            MeshRenderer::new(&rs.device, &rs.queue, samples)
        });
        let target = RenderTarget::new(&rs.device, size, renderer.samples());
        let instances = instances(shapes, models, options);
        renderer.draw(&rs.device, &rs.queue, &target, camera, &instances);
        Ok(target.read_rgba(&rs.device, &rs.queue)?)
    }
}

/// Creates missing GPU meshes and uploads stale scalars or colours.
pub fn sync_gpu(device: &wgpu::Device, queue: &wgpu::Queue, shapes: &mut [Shape]) {
    for s in shapes.iter_mut() {
        if s.gpu.is_none() {
            s.gpu = Some(isoscope_render::GpuMesh::new(device, &s.mesh));
            s.dirty = true;
        }
        if !s.dirty {
            continue;
        }
        let gpu = s.gpu.as_ref().expect("made above");
        match s.coloring {
            Coloring::Field { index, .. } => {
                if let Some(f) = s.fields.get(index) {
                    let _ = gpu.set_scalars(queue, &f.values);
                }
            }
            Coloring::Colors => {
                if let Some(c) = &s.colors {
                    let _ = gpu.set_colors(queue, c);
                }
            }
            Coloring::Plain => {}
        }
        s.dirty = false;
    }
}

/// The draw list: each shape with its model matrix and style.
fn instances<'a>(
    shapes: &'a [Shape],
    models: &[Mat4],
    options: DisplayOptions,
) -> Vec<Instance<'a>> {
    shapes
        .iter()
        .zip(models)
        .filter_map(|(s, m)| {
            let mut style = Style {
                wireframe: options.wireframe,
                flat: options.flat,
                ..Style::default()
            };
            match s.coloring {
                Coloring::Plain => style.mode = ColorMode::Plain,
                Coloring::Colors => style.mode = ColorMode::VertexColor,
                Coloring::Field {
                    colormap, range, ..
                } => {
                    style.mode = ColorMode::Scalar;
                    style.colormap = colormap;
                    style.range = range;
                    style.isolines = (options.isolines > 0).then_some(options.isolines);
                }
            }
            Some(Instance {
                mesh: s.gpu.as_ref()?,
                model: *m,
                style,
            })
        })
        .collect()
}

/// Handles the mouse in `rect` (left drag orbits, right or middle drag pans, scroll zooms,
/// double click resets) and returns the picked vertex of a click.
pub fn interact(
    ui: &mut egui::Ui,
    rect: Rect,
    camera: &mut OrbitCamera,
    home: &OrbitCamera,
    shapes: &[Shape],
    models: &[Mat4],
) -> (egui::Response, ViewEvents) {
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
    let mut events = ViewEvents::default();
    if response.dragged_by(egui::PointerButton::Primary) {
        let d = response.drag_delta();
        camera.orbit(glam::Vec2::new(d.x, d.y));
    }
    if response.dragged_by(egui::PointerButton::Secondary)
        || response.dragged_by(egui::PointerButton::Middle)
    {
        let d = response.drag_delta();
        camera.pan(
            glam::Vec2::new(d.x, d.y),
            glam::Vec2::new(rect.width(), rect.height()),
        );
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            camera.zoom((-scroll * 0.002).exp());
        }
    }
    if response.double_clicked() {
        *camera = *home;
    } else if response.clicked()
        && let Some(pos) = response.interact_pointer_pos()
    {
        let local = pos - rect.min;
        let (origin, dir) = camera.ray(
            glam::Vec2::new(local.x, local.y),
            glam::Vec2::new(rect.width(), rect.height()),
        );
        let shift = ui.input(|i| i.modifiers.shift);
        let mut best: Option<(f32, usize, u32)> = None;
        for (si, (s, m)) in shapes.iter().zip(models).enumerate() {
            if let Some(hit) =
                isoscope_render::pick(&s.positions, &s.mesh.triangles, *m, origin, dir)
                && best.is_none_or(|b| hit.t < b.0)
            {
                best = Some((hit.t, si, hit.vertex));
            }
        }
        events.picked = best.map(|(_, s, v)| (s, v, shift));
    }
    (response, events)
}

/// Screen position of vertex `v` of a shape placed by `model`, in a view occupying `rect`.
pub fn screen_position(camera: &OrbitCamera, rect: Rect, model: Mat4, p: Vec3) -> Option<Pos2> {
    let w = model.transform_point3(p);
    let px = camera.project(w, glam::Vec2::new(rect.width(), rect.height()))?;
    Some(rect.min + Vec2::new(px.x, px.y))
}

/// Paints markers (dots with a dark ring; hollow rings where `hidden`, from [`Occlusion`]) and
/// lines between the two ends of each of `links`.
#[allow(clippy::too_many_arguments)]
pub fn paint_markers(
    painter: &egui::Painter,
    camera: &OrbitCamera,
    rect: Rect,
    shapes: &[Shape],
    models: &[Mat4],
    markers: &[Marker],
    links: &[(Marker, Marker)],
    hidden: &[bool],
) {
    let pos = |m: &Marker| {
        let s = shapes.get(m.shape)?;
        let p = *s.positions.get(m.vertex as usize)?;
        screen_position(camera, rect, *models.get(m.shape)?, p)
    };
    for (a, b) in links {
        if let (Some(pa), Some(pb)) = (pos(a), pos(b)) {
            painter.line_segment(
                [pa, pb],
                Stroke::new(1.5, Color32::from_rgba_unmultiplied(20, 20, 20, 180)),
            );
        }
    }
    for (i, m) in all_markers(markers, links).enumerate() {
        if let Some(p) = pos(m) {
            if hidden.get(i).copied().unwrap_or(false) {
                // Behind the surface: a hollow ring, so it reads as "on the far side".
                painter.circle_stroke(p, 5.0, Stroke::new(2.0, m.color.gamma_multiply(0.8)));
            } else {
                painter.circle(p, 5.0, m.color, Stroke::new(1.5, Color32::from_gray(20)));
            }
        }
    }
}

/// The markers and then both ends of every link, the order of [`Occlusion::update`]'s flags.
fn all_markers<'a>(
    markers: &'a [Marker],
    links: &'a [(Marker, Marker)],
) -> impl Iterator<Item = &'a Marker> {
    markers.iter().chain(links.iter().flat_map(|(a, b)| [a, b]))
}

/// Which markers are occluded, recomputed only when the camera, the placement or the markers
/// change (each test casts a ray against every triangle: not work for every frame).
#[derive(Debug, Default)]
pub struct Occlusion {
    key: Option<(OrbitCamera, Vec<Mat4>, Vec<Marker>)>,
    hidden: Vec<bool>,
}

impl Occlusion {
    /// The occlusion flag of each of `markers` then each end of `links`.
    pub fn update(
        &mut self,
        camera: &OrbitCamera,
        shapes: &[Shape],
        models: &[Mat4],
        markers: &[Marker],
        links: &[(Marker, Marker)],
    ) -> &[bool] {
        let all: Vec<Marker> = all_markers(markers, links).copied().collect();
        let key = (*camera, models.to_vec(), all);
        if self.key.as_ref() != Some(&key) {
            self.hidden = key
                .2
                .iter()
                .map(|m| hidden(camera, shapes, models, m))
                .collect();
            self.key = Some(key);
        }
        &self.hidden
    }
}

/// Whether a marked vertex is occluded: the ray from the eye meets a surface well before it.
fn hidden(camera: &OrbitCamera, shapes: &[Shape], models: &[Mat4], m: &Marker) -> bool {
    let (Some(s), Some(model)) = (shapes.get(m.shape), models.get(m.shape)) else {
        return false;
    };
    let Some(p) = s.positions.get(m.vertex as usize) else {
        return false;
    };
    let target = model.transform_point3(*p);
    let eye = camera.eye();
    let dist = target.distance(eye);
    let dir = (target - eye) / dist.max(1e-12);
    let tolerance = camera.scene_radius * 0.01;
    shapes.iter().zip(models).any(|(o, om)| {
        isoscope_render::pick(&o.positions, &o.mesh.triangles, *om, eye, dir)
            .is_some_and(|h| h.t < dist - tolerance)
    })
}
