//! The viewer's state and frame loop: shapes and what is computed for them, the background jobs,
//! the menus, side panels and status bar around the 3D view, loading (arguments, the file dialog,
//! drag and drop) and screenshots.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use egui::{Color32, Rect};
use glam::Mat4;
use isoscope_analysis::{Correspondence, StableRegions};
use isoscope_gpu::GpuContext;
use isoscope_render::OrbitCamera;

use crate::args::Args;
use crate::compute::{self, Outcome, ShapeInput};
use crate::file_dialog::FileDialog;
use crate::geodesics::LiveEngine;
use crate::jobs::Job;
use crate::shape::Shape;
use crate::view3d::{DisplayOptions, Marker, ViewRenderer};
use isoscope_render::{Field, FieldKind};

/// The side panel's tabs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Panel {
    /// Click → distance field.
    Geodesics,
    /// Eigenvalues and eigenvectors of D_g.
    Spectrum,
    /// The intrinsic symmetry map.
    Symmetry,
    /// X → Y correspondence.
    Correspondence,
    /// Stable regions of two poses.
    Stable,
}

impl Panel {
    /// All tabs in order.
    pub const ALL: [Panel; 5] = [
        Panel::Geodesics,
        Panel::Spectrum,
        Panel::Symmetry,
        Panel::Correspondence,
        Panel::Stable,
    ];

    /// Its title.
    pub fn title(self) -> &'static str {
        match self {
            Panel::Geodesics => "Geodesics",
            Panel::Spectrum => "Spectrum",
            Panel::Symmetry => "Symmetry",
            Panel::Correspondence => "Correspondence",
            Panel::Stable => "Stable regions",
        }
    }

    /// The tab named `name` (case-insensitive, first word of the title).
    pub fn from_name(name: &str) -> Option<Panel> {
        let name = name.to_ascii_lowercase();
        Panel::ALL.into_iter().find(|p| {
            p.title()
                .to_ascii_lowercase()
                .split(' ')
                .next()
                .is_some_and(|w| w == name)
        })
    }
}

/// Ground truth of the correspondence X → Y.
#[derive(Debug, Clone, PartialEq)]
pub enum GroundTruth {
    /// None loaded.
    None,
    /// Same vertex numbering.
    Identity,
    /// Lists of corresponding vertices (0-based): points of X and their images on Y.
    Lists(Vec<u32>, Vec<u32>),
}

/// Colour of a picked vertex's marker.
pub const PICK_COLOR: Color32 = Color32::from_rgb(230, 60, 40);
/// Colour of a partner / image marker.
pub const PARTNER_COLOR: Color32 = Color32::from_rgb(40, 120, 230);

/// The viewer.
pub struct ViewerApp {
    /// Loaded shapes (at most two: X and Y).
    pub shapes: Vec<Shape>,
    /// The camera.
    pub camera: OrbitCamera,
    /// The camera a double click or "reset view" returns to.
    pub home: OrbitCamera,
    /// Model matrix of each shape (side by side).
    pub models: Vec<Mat4>,
    /// The open tab.
    pub panel: Panel,
    /// Wireframe, flat shading, isolines.
    pub display: DisplayOptions,
    /// The shape the Spectrum and Symmetry tabs work on.
    pub active: usize,
    /// The last picked (shape, vertex).
    pub picked: Option<(usize, u32)>,
    /// Sources of the shown geodesic field (on `source_shape`).
    pub sources: Vec<u32>,
    /// The shape the sources are on.
    pub source_shape: usize,
    /// Markers drawn over the view.
    pub markers: Vec<Marker>,
    /// Pairs of markers joined by a line.
    pub links: Vec<(Marker, Marker)>,
    /// Messages of failed loads and jobs, shown until dismissed.
    pub errors: Vec<String>,
    /// Eigenvector shown in the Spectrum tab (1-based, Φ^1 is the Perron vector).
    pub k: usize,
    /// Upper index of the paper's symmetry sum Σ_{k≤k0} Φ^k.
    pub k0: usize,
    /// Show the symmetry sum instead of Φ^k.
    pub show_sum: bool,
    /// The correspondence X → Y, once computed.
    pub correspondence: Option<Arc<Correspondence>>,
    /// Its stable regions.
    pub stable: Option<Arc<StableRegions>>,
    /// ε of the stable-region mask.
    pub epsilon: f64,
    /// Ground truth of the correspondence.
    pub gt: GroundTruth,
    /// Where the 3D view was drawn last frame (screen points).
    pub view_rect: Rect,
    /// Milliseconds from the last click to its distance field on screen.
    pub last_geodesic_ms: Option<f64>,
    /// Mean frame time over the last frames, ms.
    pub frame_ms: f64,
    /// The meshes' up axis is z (TOSCA) instead of y.
    pub z_up: bool,
    /// Show frame and click timings in the status bar (off in snapshot tests: they vary).
    pub show_timings: bool,
    pub(crate) job: Option<Job>,
    pub(crate) geodesic_job: Option<Job>,
    pub(crate) queued_click: Option<(usize, Vec<u32>, Instant)>,
    pub(crate) engines: Vec<Option<LiveEngine>>,
    pub(crate) dialog: Option<FileDialog>,
    pub(crate) screenshot_form: Option<(String, u32, u32)>,
    pub(crate) status: String,
    render_state: Option<egui_wgpu::RenderState>,
    gpu: Option<GpuContext>,
    view: Option<ViewRenderer>,
    shown_click: Option<Instant>,
    frame_times: VecDeque<f64>,
    last_frame: Option<Instant>,
    auto_screenshot: Option<(PathBuf, (u32, u32), u32)>,
    pending: Vec<Outcome>,
    occlusion: crate::view3d::Occlusion,
    measure: Option<(u32, u32, Option<Instant>)>,
}

impl ViewerApp {
    /// A viewer on the UI's wgpu device (when there is one), loaded from `args`.
    pub fn new(render_state: Option<egui_wgpu::RenderState>, args: &Args) -> Self {
        let gpu = render_state.as_ref().and_then(|rs| {
            let info = rs.adapter.get_info();
            // lavapipe is slower than the CPU engine: live geodesics use the CPU there.
            (info.device_type != wgpu::DeviceType::Cpu)
                .then(|| GpuContext::from_device(&rs.adapter, rs.device.clone(), rs.queue.clone()))
        });
        let mut app = ViewerApp {
            shapes: Vec::new(),
            camera: OrbitCamera::default(),
            home: OrbitCamera::default(),
            models: Vec::new(),
            panel: Panel::Geodesics,
            display: DisplayOptions::default(),
            active: 0,
            picked: None,
            sources: Vec::new(),
            source_shape: 0,
            markers: Vec::new(),
            links: Vec::new(),
            errors: Vec::new(),
            k: 2,
            k0: 5,
            show_sum: false,
            correspondence: None,
            stable: None,
            epsilon: 0.0,
            gt: GroundTruth::None,
            view_rect: Rect::NOTHING,
            last_geodesic_ms: None,
            frame_ms: 0.0,
            show_timings: true,
            z_up: args.up == "z",
            job: None,
            geodesic_job: None,
            queued_click: None,
            engines: Vec::new(),
            dialog: None,
            screenshot_form: None,
            status: String::new(),
            view: render_state.as_ref().map(ViewRenderer::new),
            render_state,
            gpu,
            shown_click: None,
            frame_times: VecDeque::new(),
            last_frame: None,
            auto_screenshot: None,
            pending: Vec::new(),
            occlusion: Default::default(),
            measure: args.measure_frames.map(|n| (n.max(1), 0, None)),
        };
        for m in &args.meshes {
            app.open_mesh(m);
        }
        for f in &args.fields {
            app.open_fields(f);
        }
        for (i, d) in args.distances.iter().enumerate() {
            app.open_distances(d, i);
        }
        if let Some(gt) = &args.gt
            && let Err(e) = app.set_ground_truth(gt)
        {
            app.errors.push(format!("{e:#}"));
        }
        if let Some(p) = args.panel.as_deref() {
            match Panel::from_name(p) {
                Some(p) => app.panel = p,
                None => app.errors.push(format!("--panel {p}: not a panel")),
            }
        }
        if let Some(path) = &args.screenshot {
            match args.size() {
                Ok(size) => app.auto_screenshot = Some((path.clone(), size, 3)),
                Err(e) => app.errors.push(format!("{e:#}")),
            }
        }
        app
    }

    /// Whether live geodesics run on the GPU.
    pub fn gpu_engine(&self) -> Option<&GpuContext> {
        self.gpu.as_ref()
    }

    /// Opens a mesh: the first becomes X, the second Y; a third replaces Y.
    pub fn open_mesh(&mut self, path: &Path) -> bool {
        match Shape::load(path) {
            Ok(shape) => {
                if self.shapes.len() >= 2 {
                    self.shapes.truncate(1);
                    self.engines.truncate(1);
                }
                self.shapes.push(shape);
                self.engines.push(None);
                self.correspondence = None;
                self.stable = None;
                self.markers.clear();
                self.links.clear();
                self.relayout();
                true
            }
            Err(e) => {
                self.errors.push(format!("{e:#}"));
                false
            }
        }
    }

    /// Adds the fields of a file to the first shape of matching vertex count.
    pub fn open_fields(&mut self, path: &Path) -> bool {
        let mut last = None;
        for s in self.shapes.iter_mut() {
            match s.add_fields_from(path) {
                Ok(_) => {
                    let k = s.fields.len();
                    if s.shown_field().is_none() {
                        s.show_field(k.saturating_sub(1));
                    }
                    self.status = format!("fields of {} on {}", path.display(), s.name);
                    return true;
                }
                Err(e) => last = Some(e),
            }
        }
        self.errors.push(match last {
            Some(e) => format!("{e:#}"),
            None => format!("{}: load a mesh before its fields", path.display()),
        });
        false
    }

    /// Reads a cached distance matrix for shape `index` (or the first shape without one).
    pub fn open_distances(&mut self, path: &Path, index: usize) -> bool {
        let index = if index < self.shapes.len() {
            index
        } else {
            match self.shapes.iter().position(|s| s.distances.is_none()) {
                Some(i) => i,
                None => {
                    self.errors
                        .push(format!("{}: no mesh for these distances", path.display()));
                    return false;
                }
            }
        };
        match self.shapes[index].load_distances(path) {
            Ok(()) => true,
            Err(e) => {
                self.errors.push(format!("{e:#}"));
                false
            }
        }
    }

    /// Opens a file by its kind: `.npz` fields, `.npy` distances, anything else a mesh.
    pub fn open_any(&mut self, path: &Path) -> bool {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        match ext.as_str() {
            "npz" => self.open_fields(path),
            "npy" => self.open_distances(path, usize::MAX),
            _ => self.open_mesh(path),
        }
    }

    /// Parses `identity` or `A.vts,B.vts` as the correspondence ground truth.
    pub fn set_ground_truth(&mut self, spec: &str) -> anyhow::Result<()> {
        if spec == "identity" {
            self.gt = GroundTruth::Identity;
            return Ok(());
        }
        let (a, b) = spec
            .split_once(',')
            .ok_or_else(|| anyhow::anyhow!("--gt {spec}: `identity` or `A.vts,B.vts`"))?;
        // Without a loaded mesh the ids cannot be checked against it yet.
        let nx = self.shapes.first().map_or(usize::MAX, Shape::vertex_count);
        let ny = self.shapes.get(1).map_or(usize::MAX, Shape::vertex_count);
        let pa = isoscope_mesh::io::read_ids(Path::new(a), nx, None, true)?;
        let pb = isoscope_mesh::io::read_ids(Path::new(b), ny, Some(pa.len()), true)?;
        self.gt = GroundTruth::Lists(pa, pb);
        Ok(())
    }

    /// Places the shapes side by side and fits the camera to them.
    pub fn relayout(&mut self) {
        let up = if self.z_up {
            isoscope_render::layout::z_up_to_y_up()
        } else {
            Mat4::IDENTITY
        };
        let boxes: Vec<_> = self
            .shapes
            .iter()
            .map(|s| isoscope_render::layout::transformed_bounds(up, s.positions.iter().copied()))
            .collect();
        // Look at the broad side of the first shape, the shapes laid out along the horizontal.
        let Some(&first) = boxes.first() else {
            self.models.clear();
            return;
        };
        let right = isoscope_render::layout::broadside(first).1;
        let (models, _) = isoscope_render::layout::side_by_side_along(&boxes, 0.15, right);
        let models: Vec<Mat4> = models.into_iter().map(|m| m * up).collect();
        let points = self.shapes.iter().zip(&models).flat_map(|(s, m)| {
            let m = *m;
            s.positions.iter().map(move |p| m.transform_point3(*p))
        });
        self.camera = isoscope_render::layout::framing(first, points);
        self.home = self.camera;
        self.models = models;
        self.active = self.active.min(self.shapes.len().saturating_sub(1));
    }

    /// What a job needs about shape `i` (cheap clones; for `compute` functions run elsewhere).
    pub fn input(&self, i: usize) -> ShapeInput {
        let s = &self.shapes[i];
        ShapeInput {
            index: i,
            name: s.name.clone(),
            mesh: Arc::new(s.mesh.clone()),
            topology: Arc::new(s.topology.clone()),
            distances: s.distances.clone(),
            spectrum: s.spectrum.clone(),
        }
    }

    /// Starts a long job unless one is running.
    pub(crate) fn start_job(
        &mut self,
        ctx: &egui::Context,
        label: &str,
        work: impl FnOnce(
            &crate::jobs::Progress,
            &std::sync::mpsc::Sender<Outcome>,
        ) -> anyhow::Result<()>
        + Send
        + 'static,
    ) {
        if self.job.is_some() {
            self.status = "a computation is running: wait for it or cancel it".into();
            return;
        }
        let c = ctx.clone();
        self.job = Some(Job::spawn(label, move || c.request_repaint(), work));
    }

    /// Computes the spectrum of shape `i` (and its distances when missing).
    pub fn start_spectrum(&mut self, ctx: &egui::Context, i: usize) {
        let input = self.input(i);
        self.start_job(ctx, &format!("spectrum of {}", input.name), move |p, tx| {
            compute::analyse(&input, p, tx).map(|_| ())
        });
    }

    /// Computes the symmetry map of shape `i`.
    pub fn start_symmetry(&mut self, ctx: &egui::Context, i: usize) {
        let input = self.input(i);
        self.start_job(ctx, &format!("symmetry of {}", input.name), move |p, tx| {
            compute::symmetry(&input, p, tx)
        });
    }

    /// Computes the correspondence X → Y.
    pub fn start_correspondence(&mut self, ctx: &egui::Context) {
        if self.shapes.len() < 2 {
            self.status = "load a second mesh for a correspondence".into();
            return;
        }
        let (x, y) = (self.input(0), self.input(1));
        self.start_job(
            ctx,
            &format!("correspondence {} → {}", x.name, y.name),
            move |p, tx| compute::correspondence(&x, &y, p, tx),
        );
    }

    /// Distance field from `sources` on shape `shape`, in the background (queued behind a
    /// running one).
    pub fn start_geodesic(&mut self, ctx: &egui::Context, shape: usize, sources: Vec<u32>) {
        let clicked = Instant::now();
        if self.geodesic_job.is_some() {
            self.queued_click = Some((shape, sources, clicked));
            return;
        }
        self.spawn_geodesic(ctx, shape, sources, clicked);
    }

    /// The live engine of shape `shape`, built on first use and kept.
    fn engine(&mut self, shape: usize) -> anyhow::Result<LiveEngine> {
        if let Some(e) = &self.engines[shape] {
            return Ok(e.clone());
        }
        let s = &self.shapes[shape];
        let e = LiveEngine::new(&s.mesh, &s.topology, self.gpu.as_ref())?;
        self.engines[shape] = Some(e.clone());
        Ok(e)
    }

    fn spawn_geodesic(
        &mut self,
        ctx: &egui::Context,
        shape: usize,
        sources: Vec<u32>,
        clicked: Instant,
    ) {
        let n = self.shapes[shape].vertex_count();
        let engine = match self.engine(shape) {
            Ok(e) => e,
            Err(e) => {
                self.errors.push(format!("{e:#}"));
                return;
            }
        };
        let c = ctx.clone();
        self.geodesic_job = Some(Job::spawn(
            "geodesic field",
            move || c.request_repaint(),
            move |_, tx| {
                let field = engine.field(n, &sources)?;
                let _ = tx.send(Outcome::Geodesic {
                    shape,
                    sources,
                    field,
                    engine: engine.name(),
                    clicked,
                });
                Ok(())
            },
        ));
    }

    /// Distance field computed now, on this thread (for tests and the CLI's batch use).
    pub fn geodesic_now(&mut self, shape: usize, sources: Vec<u32>) -> anyhow::Result<()> {
        let engine = self.engine(shape)?;
        let field = engine.field(self.shapes[shape].vertex_count(), &sources)?;
        self.apply(Outcome::Geodesic {
            shape,
            sources,
            field,
            engine: engine.name(),
            clicked: Instant::now(),
        });
        Ok(())
    }

    /// Runs a job's work on this thread and applies what it sends (for tests and batch use).
    pub fn run_now(
        &mut self,
        work: impl FnOnce(
            &crate::jobs::Progress,
            &std::sync::mpsc::Sender<Outcome>,
        ) -> anyhow::Result<()>
        + Send
        + 'static,
    ) {
        let mut job = Job::spawn("now", || {}, work);
        for o in job.wait() {
            self.apply(o);
        }
    }

    /// Applies one result from a job.
    pub fn apply(&mut self, outcome: Outcome) {
        match outcome {
            Outcome::Distances { shape, matrix } => {
                if let Some(s) = self.shapes.get_mut(shape) {
                    s.distances = Some(matrix);
                }
            }
            Outcome::Spectrum { shape, spectrum } => {
                if let Some(s) = self.shapes.get_mut(shape) {
                    s.spectrum = Some(spectrum);
                    self.active = shape;
                    self.show_eigenvector();
                }
            }
            Outcome::Symmetry { shape, map } => {
                if let Some(s) = self.shapes.get_mut(shape) {
                    let measure: Vec<f32> = map.measure.iter().map(|&v| v as f32).collect();
                    s.symmetry = Some(map);
                    s.show_new_field(Field::with_kind(
                        "symmetry measure",
                        measure,
                        FieldKind::Sequential,
                    ));
                }
            }
            Outcome::Correspondence { result, stable } => {
                self.epsilon = stable.epsilon;
                self.correspondence = Some(result);
                self.stable = Some(stable);
                self.show_correspondence();
            }
            Outcome::Geodesic {
                shape,
                sources,
                field,
                engine,
                clicked,
            } => {
                if let Some(s) = self.shapes.get_mut(shape) {
                    s.show_new_field(Field::with_kind(
                        "geodesic distance",
                        field,
                        FieldKind::Sequential,
                    ));
                    if self.display.isolines == 0 {
                        self.display.isolines = 16;
                    }
                    self.sources = sources;
                    self.source_shape = shape;
                    self.shown_click = Some(clicked);
                    self.status = format!("distance field by the {engine}");
                }
            }
            Outcome::Failed(e) => self.errors.push(e),
            Outcome::Cancelled => self.status = "cancelled".into(),
        }
    }

    /// Shows Φ^k (or the symmetry sum) of the active shape.
    pub fn show_eigenvector(&mut self) {
        let Some(s) = self.shapes.get_mut(self.active) else {
            return;
        };
        let Some(sp) = s.spectrum.clone() else { return };
        let kmax = sp.k();
        self.k = self.k.clamp(1, kmax);
        self.k0 = self.k0.clamp(1, kmax);
        let field = if self.show_sum {
            let mut sum = vec![0.0f32; sp.n];
            for j in 0..self.k0 {
                for (o, v) in sum.iter_mut().zip(sp.vector(j)) {
                    *o += *v as f32;
                }
            }
            Field::with_kind(format!("Σ Φ^k, k ≤ {}", self.k0), sum, FieldKind::Signed)
        } else {
            let v: Vec<f32> = sp.vector(self.k - 1).iter().map(|&x| x as f32).collect();
            Field::with_kind(format!("Φ^{}", self.k), v, FieldKind::Signed)
        };
        // One slot for the spectrum's field, renamed as k moves.
        if let Some(i) = s
            .fields
            .iter()
            .position(|f| f.name.starts_with("Φ^") || f.name.starts_with("Σ Φ^k"))
        {
            s.fields[i] = field;
            s.show_field(i);
        } else {
            s.show_new_field(field);
        }
    }

    /// Colours X by its coordinates and Y by the transfer through the map, adds the stability
    /// field, the stable mask and (with ground truth) the error.
    pub fn show_correspondence(&mut self) {
        let Some(c) = self.correspondence.clone() else {
            return;
        };
        if self.shapes.len() < 2 {
            return;
        }
        let cx = crate::transfer::coordinate_colors(&self.shapes[0].mesh);
        let ny = self.shapes[1].vertex_count();
        let cy = crate::transfer::transfer_colors(&cx, &c.map, &self.shapes[1].topology, ny);
        self.shapes[0].show_colors(cx);
        self.shapes[1].show_colors(cy);
        let stability: Vec<f32> = c.stability.iter().map(|&v| v as f32).collect();
        self.shapes[0].set_field(Field::with_kind(
            "stability",
            stability,
            FieldKind::Sequential,
        ));
        if let Some(st) = &self.stable {
            let ld: Vec<f32> = st.local_distortion.iter().map(|&v| v as f32).collect();
            self.shapes[0].set_field(Field::with_kind(
                "local distortion",
                ld,
                FieldKind::Sequential,
            ));
        }
        self.update_mask();
        if let Some(err) = self.error_field() {
            self.shapes[0].set_field(Field::with_kind(
                "correspondence error",
                err,
                FieldKind::Sequential,
            ));
        }
    }

    /// Per-vertex error of the correspondence against the ground truth (NaN where unknown),
    /// d_Y(π(p), π_gt(p)) / √area(Y); needs Y's distances.
    pub fn error_field(&self) -> Option<Vec<f32>> {
        let c = self.correspondence.as_ref()?;
        let y = self.shapes.get(1)?;
        let dy = y.distances.as_ref()?;
        let ny = y.vertex_count();
        let (points, truth): (Vec<u32>, Vec<u32>) = match &self.gt {
            GroundTruth::None => return None,
            GroundTruth::Identity => {
                if c.map.len() != ny {
                    return None;
                }
                ((0..ny as u32).collect(), (0..ny as u32).collect())
            }
            GroundTruth::Lists(a, b) => (a.clone(), b.clone()),
        };
        let e = isoscope_analysis::map_error_at(
            dy.as_slice(),
            ny,
            y.area(),
            &c.map,
            &points,
            &truth,
            None,
        )
        .ok()?;
        let mut field = vec![f32::NAN; c.map.len()];
        for (&p, &v) in points.iter().zip(&e.per_point) {
            if let Some(f) = field.get_mut(p as usize) {
                *f = v as f32;
            }
        }
        Some(field)
    }

    /// The S_XY mask for the current ε on X (1 inside, 0 outside).
    pub fn update_mask(&mut self) {
        let Some(c) = &self.correspondence else {
            return;
        };
        let mask: Vec<f32> = c
            .stability
            .iter()
            .map(|&s| if s <= self.epsilon { 1.0 } else { 0.0 })
            .collect();
        if let Some(x) = self.shapes.first_mut() {
            x.set_field(Field::with_kind("stable region", mask, FieldKind::Mask));
        }
    }

    /// Handles a pick in the 3D view according to the open tab.
    pub fn on_pick(&mut self, ctx: &egui::Context, shape: usize, vertex: u32, shift: bool) {
        self.picked = Some((shape, vertex));
        self.markers.clear();
        self.links.clear();
        let pick = Marker {
            shape,
            vertex,
            color: PICK_COLOR,
        };
        match self.panel {
            Panel::Geodesics => {
                let mut sources = if shift && shape == self.source_shape {
                    self.sources.clone()
                } else {
                    Vec::new()
                };
                if !sources.contains(&vertex) {
                    sources.push(vertex);
                }
                for &v in &sources {
                    self.markers.push(Marker {
                        shape,
                        vertex: v,
                        color: PICK_COLOR,
                    });
                }
                self.start_geodesic(ctx, shape, sources);
            }
            Panel::Spectrum => self.markers.push(pick),
            Panel::Symmetry => match self.shapes[shape].symmetry.as_ref() {
                Some(sym) => {
                    let partner = Marker {
                        shape,
                        vertex: sym.map[vertex as usize],
                        color: PARTNER_COLOR,
                    };
                    self.links.push((pick, partner));
                }
                None => self.markers.push(pick),
            },
            Panel::Correspondence | Panel::Stable => {
                let image = self.correspondence.as_ref().and_then(|c| {
                    if shape == 0 {
                        Some(Marker {
                            shape: 1,
                            vertex: c.map[vertex as usize],
                            color: PARTNER_COLOR,
                        })
                    } else {
                        c.map.iter().position(|&q| q == vertex).map(|p| Marker {
                            shape: 0,
                            vertex: p as u32,
                            color: PARTNER_COLOR,
                        })
                    }
                });
                match image {
                    Some(m) => self.links.push((pick, m)),
                    None => self.markers.push(pick),
                }
            }
        }
    }

    /// Saves the 3D view at `size` as a PNG.
    pub fn save_screenshot(&mut self, path: &Path, size: (u32, u32)) -> anyhow::Result<()> {
        let (Some(rs), Some(view)) = (self.render_state.clone(), self.view.as_mut()) else {
            anyhow::bail!("no GPU renderer: the viewer runs without wgpu");
        };
        let rgba = view.capture(
            &rs,
            &mut self.shapes,
            &self.models,
            &self.camera,
            self.display,
            size,
        )?;
        isoscope_render::image::write_png(path, size.0, size.1, &rgba)?;
        self.status = format!("saved {}", path.display());
        Ok(())
    }

    fn poll_jobs(&mut self) {
        for slot in [&mut self.job, &mut self.geodesic_job] {
            let Some(job) = slot.as_mut() else { continue };
            let outcomes = job.poll();
            let done = job.finished();
            if done {
                *slot = None;
            }
            for o in outcomes {
                self.pending.push(o);
            }
        }
        for o in std::mem::take(&mut self.pending) {
            self.apply(o);
        }
    }

    fn frame_timing(&mut self) {
        let now = Instant::now();
        if let Some(last) = self.last_frame {
            self.frame_times
                .push_back(now.duration_since(last).as_secs_f64() * 1e3);
            if self.frame_times.len() > 30 {
                self.frame_times.pop_front();
            }
            self.frame_ms = self.frame_times.iter().sum::<f64>() / self.frame_times.len() as f64;
        }
        self.last_frame = Some(now);
    }

    /// One frame of the whole UI.
    pub fn frame(&mut self, ui: &mut egui::Ui) {
        self.frame_timing();
        let ctx = ui.ctx().clone();
        self.poll_jobs();
        if self.geodesic_job.is_none()
            && let Some((shape, sources, clicked)) = self.queued_click.take()
        {
            self.spawn_geodesic(&ctx, shape, sources, clicked);
        }
        let dropped: Vec<PathBuf> = ctx.input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
                .collect()
        });
        for p in dropped {
            self.open_any(&p);
        }
        crate::panels::menu_bar(self, ui);
        crate::panels::status_bar(self, ui);
        crate::panels::side_panel(self, ui);
        crate::panels::colorbar_panel(self, ui);
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.central(ui));
        crate::panels::windows(self, &ctx);
        if self.job.is_some() || self.geodesic_job.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        }
        if let Some((total, done, start)) = self.measure.take() {
            // The first frames load fonts and upload meshes: the clock starts at frame 3.
            let start = if done == 3 {
                Some(Instant::now())
            } else {
                start
            };
            if done >= total + 3 {
                let ms = start.map_or(0.0, |s| s.elapsed().as_secs_f64() * 1e3 / total as f64);
                println!(
                    "frames: {total}, mean frame time {ms:.1} ms ({:.1} fps)",
                    1e3 / ms.max(1e-9)
                );
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            } else {
                self.measure = Some((total, done + 1, start));
                ctx.request_repaint();
            }
        }
        if let Some((path, size, frames)) = self.auto_screenshot.take() {
            if frames > 0 || self.job.is_some() {
                self.auto_screenshot = Some((path, size, frames.saturating_sub(1)));
                ctx.request_repaint();
            } else {
                match self.save_screenshot(&path, size) {
                    Ok(()) => println!("saved {}", path.display()),
                    Err(e) => {
                        eprintln!("error: {e:#}");
                        std::process::exit(1);
                    }
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        self.view_rect = rect;
        if self.shapes.is_empty() {
            ui.centered_and_justified(|ui| {
                ui.label("Open a mesh (File ▸ Open mesh…) or drop a file here.");
            });
            return;
        }
        let (_, events) = crate::view3d::interact(
            ui,
            rect,
            &mut self.camera,
            &self.home,
            &self.shapes,
            &self.models,
        );
        let ppp = ui.ctx().pixels_per_point();
        let size = (
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        );
        if let (Some(rs), Some(view)) = (self.render_state.clone(), self.view.as_mut()) {
            let id = view.draw(
                &rs,
                &mut self.shapes,
                &self.models,
                &self.camera,
                self.display,
                size,
            );
            ui.painter().image(
                id,
                rect,
                Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                Color32::WHITE,
            );
        } else {
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "no wgpu renderer",
                egui::FontId::proportional(16.0),
                Color32::GRAY,
            );
        }
        if let Some(clicked) = self.shown_click.take() {
            self.last_geodesic_ms = Some(clicked.elapsed().as_secs_f64() * 1e3);
        }
        let hidden = self.occlusion.update(
            &self.camera,
            &self.shapes,
            &self.models,
            &self.markers,
            &self.links,
        );
        crate::view3d::paint_markers(
            ui.painter(),
            &self.camera,
            rect,
            &self.shapes,
            &self.models,
            &self.markers,
            &self.links,
            hidden,
        );
        if let Some((s, v, shift)) = events.picked {
            let ctx = ui.ctx().clone();
            self.on_pick(&ctx, s, v, shift);
        }
    }
}

impl eframe::App for ViewerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.frame(ui);
    }
}
