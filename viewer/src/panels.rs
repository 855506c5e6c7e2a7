//! The UI around the 3D view: menu bar, status bar with job progress, the side panel's tabs
//! (Geodesics, Spectrum, Symmetry, Correspondence, Stable regions), colour bars, and windows
//! (errors, file dialog, screenshot).

use egui::{Color32, Rect, Sense, Stroke, Vec2, pos2};

use crate::app::{GroundTruth, Panel, ViewerApp};
use crate::file_dialog::{FileDialog, Purpose};
use crate::shape::Coloring;

/// File and View menus.
pub fn menu_bar(app: &mut ViewerApp, ui: &mut egui::Ui) {
    egui::Panel::top("menu").show(ui, |ui| {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                for (label, purpose) in [
                    ("Open mesh…", Purpose::Mesh),
                    ("Open fields…", Purpose::Fields),
                    ("Open distance matrix…", Purpose::Distances),
                ] {
                    if ui.button(label).clicked() {
                        app.dialog = Some(FileDialog::new(purpose));
                    }
                }
                ui.separator();
                if ui.button("Save screenshot…").clicked() {
                    app.screenshot_form = Some(("isoscope-view.png".into(), 1600, 1000));
                }
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
            ui.menu_button("View", |ui| {
                ui.checkbox(&mut app.display.wireframe, "Wireframe");
                ui.checkbox(&mut app.display.flat, "Flat shading");
                ui.add(egui::Slider::new(&mut app.display.isolines, 0..=64).text("isolines"));
                if ui.checkbox(&mut app.z_up, "Z is up (TOSCA)").changed() {
                    app.relayout();
                }
                if ui.button("Reset view").clicked() {
                    app.camera = app.home;
                }
            });
        });
    });
}

/// Job progress (with Cancel), status message, frame time.
pub fn status_bar(app: &mut ViewerApp, ui: &mut egui::Ui) {
    egui::Panel::bottom("status").show(ui, |ui| {
        ui.horizontal(|ui| {
            if let Some(job) = &app.job {
                let (stage, fraction) = job.progress.snapshot();
                ui.label(format!("{}: {stage}", job.label));
                let bar = match fraction {
                    Some(f) => egui::ProgressBar::new(f).show_percentage(),
                    None => egui::ProgressBar::new(0.0).animate(true),
                };
                ui.add(bar.desired_width(160.0));
                ui.label(format!("{:.0} s", job.started.elapsed().as_secs_f64()));
                if ui.button("Cancel").clicked() {
                    job.cancel();
                }
            } else {
                ui.label(&app.status);
            }
            if !app.show_timings {
                return;
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if app.frame_ms > 0.0 {
                    ui.label(format!("{:.1} ms/frame", app.frame_ms));
                }
                if let Some(ms) = app.last_geodesic_ms {
                    ui.label(format!("click → field {ms:.0} ms"));
                }
            });
        });
    });
}

/// The tabs and the shapes' field choice.
pub fn side_panel(app: &mut ViewerApp, ui: &mut egui::Ui) {
    egui::Panel::left("tabs")
        .default_size(300.0)
        .show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                for p in Panel::ALL {
                    ui.selectable_value(&mut app.panel, p, p.title());
                }
            });
            ui.separator();
            egui::ScrollArea::vertical().show(ui, |ui| {
                shapes_ui(app, ui);
                ui.separator();
                let ctx = ui.ctx().clone();
                match app.panel {
                    Panel::Geodesics => geodesics_ui(app, ui),
                    Panel::Spectrum => spectrum_ui(app, ui, &ctx),
                    Panel::Symmetry => symmetry_ui(app, ui, &ctx),
                    Panel::Correspondence => correspondence_ui(app, ui, &ctx),
                    Panel::Stable => stable_ui(app, ui, &ctx),
                }
            });
        });
}

fn shapes_ui(app: &mut ViewerApp, ui: &mut egui::Ui) {
    if app.shapes.is_empty() {
        ui.label("No mesh loaded.");
        return;
    }
    for (i, s) in app.shapes.iter_mut().enumerate() {
        let role = if i == 0 { "X" } else { "Y" };
        ui.label(egui::RichText::new(format!("{role}: {}", s.name)).strong());
        ui.label(format!(
            "{} vertices, {} triangles{}",
            s.vertex_count(),
            s.mesh.triangle_count(),
            if s.distances.is_some() {
                ", D_g loaded"
            } else {
                ""
            }
        ));
        let current = match s.coloring {
            Coloring::Plain => "plain".to_string(),
            Coloring::Colors => "colours".to_string(),
            Coloring::Field { index, .. } => s
                .fields
                .get(index)
                .map(|f| f.name.clone())
                .unwrap_or_default(),
        };
        let mut choice: Option<Option<usize>> = None;
        egui::ComboBox::new(("field", i), "field")
            .selected_text(current)
            .width(220.0)
            .show_ui(ui, |ui| {
                if ui
                    .selectable_label(matches!(s.coloring, Coloring::Plain), "plain")
                    .clicked()
                {
                    choice = Some(None);
                }
                for (fi, f) in s.fields.iter().enumerate() {
                    let on = matches!(s.coloring, Coloring::Field { index, .. } if index == fi);
                    if ui.selectable_label(on, &f.name).clicked() {
                        choice = Some(Some(fi));
                    }
                }
            });
        if s.colors.is_some() && ui.small_button("show colours").clicked() {
            s.coloring = Coloring::Colors;
            s.dirty = true;
        }
        match choice {
            Some(None) => s.coloring = Coloring::Plain,
            Some(Some(fi)) => s.show_field(fi),
            None => {}
        }
        ui.add_space(4.0);
    }
}

fn shape_selector(app: &mut ViewerApp, ui: &mut egui::Ui) {
    if app.shapes.len() > 1 {
        ui.horizontal(|ui| {
            ui.label("shape:");
            for i in 0..app.shapes.len() {
                let label = if i == 0 { "X" } else { "Y" };
                ui.selectable_value(&mut app.active, i, label);
            }
        });
    }
}

fn geodesics_ui(app: &mut ViewerApp, ui: &mut egui::Ui) {
    ui.label("Click a vertex: its geodesic distance field. Shift-click adds sources.");
    let engine = match app.gpu_engine() {
        Some(g) => format!("GPU FIM on {}", g.info.name),
        None => "CPU FIM (fast-marching order)".to_string(),
    };
    ui.label(format!("engine: {engine}"));
    if !app.sources.is_empty() {
        ui.label(format!("sources: {:?}", app.sources));
        if ui.button("Clear sources").clicked() {
            app.sources.clear();
            app.markers.clear();
        }
    }
    ui.add(egui::Slider::new(&mut app.display.isolines, 0..=64).text("isolines"));
    if let Some(ms) = app.last_geodesic_ms.filter(|_| app.show_timings) {
        ui.label(format!("last click → field on screen: {ms:.1} ms"));
    }
}

/// Bar chart of λ_k / |λ_1| with the shown k highlighted.
fn eigenvalue_plot(ui: &mut egui::Ui, values: &[f64], shown: usize) -> Option<usize> {
    let (rect, response) = ui.allocate_exact_size(
        Vec2::new(ui.available_width().min(280.0), 90.0),
        Sense::click(),
    );
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 2.0, Color32::from_gray(245));
    let mid = rect.center().y;
    p.line_segment(
        [pos2(rect.left(), mid), pos2(rect.right(), mid)],
        Stroke::new(1.0, Color32::GRAY),
    );
    let scale = values.first().map(|v| v.abs()).unwrap_or(1.0).max(1e-30);
    let w = rect.width() / values.len().max(1) as f32;
    for (i, &v) in values.iter().enumerate() {
        // sqrt keeps the small eigenvalues visible beside the Perron value.
        let h = ((v.abs() / scale).sqrt() as f32) * rect.height() * 0.48;
        let x0 = rect.left() + i as f32 * w + 1.0;
        let (top, bottom) = if v >= 0.0 {
            (mid - h, mid)
        } else {
            (mid, mid + h)
        };
        let color = if i + 1 == shown {
            Color32::from_rgb(230, 90, 30)
        } else {
            Color32::from_rgb(70, 110, 170)
        };
        p.rect_filled(
            Rect::from_min_max(pos2(x0, top), pos2(x0 + w - 2.0, bottom)),
            0.0,
            color,
        );
    }
    let clicked = response
        .clicked()
        .then(|| response.interact_pointer_pos())
        .flatten();
    clicked.map(|pos| ((pos.x - rect.left()) / w) as usize + 1)
}

fn spectrum_ui(app: &mut ViewerApp, ui: &mut egui::Ui, ctx: &egui::Context) {
    if app.shapes.is_empty() {
        return;
    }
    shape_selector(app, ui);
    let i = app.active;
    let Some(sp) = app.shapes[i].spectrum.clone() else {
        let n = app.shapes[i].vertex_count();
        ui.label(format!(
            "D_g needs {:.0} MiB for {n} vertices.",
            isoscope_geodesic::matrix_bytes(n, n) as f64 / (1 << 20) as f64
        ));
        if ui
            .add_enabled(
                app.job.is_none(),
                egui::Button::new("Compute D_g and its spectrum"),
            )
            .clicked()
        {
            app.start_spectrum(ctx, i);
        }
        return;
    };
    ui.label(format!(
        "top {} eigenvalues of D_g (λ / |λ₁|, √ scale):",
        sp.k()
    ));
    if let Some(k) = eigenvalue_plot(ui, &sp.values, if app.show_sum { 0 } else { app.k }) {
        app.k = k.clamp(1, sp.k());
        app.show_sum = false;
        app.show_eigenvector();
    }
    ui.label(format!(
        "λ_{} = {:.4}",
        app.k,
        sp.values[app.k.clamp(1, sp.k()) - 1]
    ));
    let mut changed = ui
        .add(egui::Slider::new(&mut app.k, 1..=sp.k()).text("k"))
        .changed();
    if changed {
        app.show_sum = false;
    }
    changed |= ui
        .checkbox(&mut app.show_sum, "the paper's symmetry sum Σ_{k≤k0} Φ^k")
        .changed();
    if app.show_sum {
        changed |= ui
            .add(egui::Slider::new(&mut app.k0, 1..=sp.k()).text("k0"))
            .changed();
    }
    if changed {
        app.show_eigenvector();
    }
    if let Some((s, v)) = app.picked
        && s == i
        && let Some(f) = app.shapes[i].shown_field()
    {
        ui.label(format!("vertex {v}: {:.5}", f.values[v as usize]));
    }
}

fn symmetry_ui(app: &mut ViewerApp, ui: &mut egui::Ui, ctx: &egui::Context) {
    if app.shapes.is_empty() {
        return;
    }
    shape_selector(app, ui);
    let i = app.active;
    let Some(sym) = app.shapes[i].symmetry.clone() else {
        if ui
            .add_enabled(
                app.job.is_none(),
                egui::Button::new("Compute the symmetry map"),
            )
            .clicked()
        {
            app.start_symmetry(ctx, i);
        }
        return;
    };
    ui.label(format!(
        "ε (95th percentile of the measure): {:.4}",
        sym.epsilon
    ));
    ui.label(format!("geodesic distortion of s: {:.4}", sym.distortion));
    let flips: Vec<&str> = sym
        .signs
        .iter()
        .map(|&s| if s < 0.0 { "−" } else { "+" })
        .collect();
    ui.label(format!("sign pattern: {}", flips.join("")));
    ui.label("Click a vertex: its symmetric partner s(p) is marked in blue.");
    if let Some((s, v)) = app.picked
        && s == i
    {
        ui.label(format!("s({v}) = {}", sym.map[v as usize]));
    }
    if ui.button("show the symmetry measure").clicked()
        && let Some(fi) = app.shapes[i].field_index("symmetry measure")
    {
        app.shapes[i].show_field(fi);
    }
}

fn correspondence_ui(app: &mut ViewerApp, ui: &mut egui::Ui, ctx: &egui::Context) {
    if app.shapes.len() < 2 {
        ui.label("Load a second mesh (File ▸ Open mesh…) to match X to Y.");
        return;
    }
    let Some(c) = app.correspondence.clone() else {
        if ui
            .add_enabled(
                app.job.is_none(),
                egui::Button::new("Compute the correspondence X → Y"),
            )
            .clicked()
        {
            app.start_correspondence(ctx);
        }
        gt_label(app, ui);
        return;
    };
    ui.label(format!("C_XY = {:.4}", c.c_xy));
    ui.label(format!("geodesic distortion: {:.4}", c.distortion));
    gt_label(app, ui);
    ui.horizontal_wrapped(|ui| {
        if ui.button("colour transfer").clicked() {
            app.show_correspondence();
        }
        if let Some(fi) = app.shapes[0].field_index("correspondence error")
            && ui.button("error heat map").clicked()
        {
            app.shapes[0].show_field(fi);
        }
    });
    if let Some(fi) = app.shapes[0].field_index("correspondence error") {
        let f = &app.shapes[0].fields[fi];
        let finite: Vec<f32> = f.values.iter().copied().filter(|v| v.is_finite()).collect();
        let mean = finite.iter().sum::<f32>() / finite.len().max(1) as f32;
        let within =
            finite.iter().filter(|&&v| v <= 0.25).count() as f32 / finite.len().max(1) as f32;
        ui.label(format!(
            "mean geodesic error {mean:.4} (÷√area), {:.1} % within 0.25",
            within * 100.0
        ));
    }
    ui.label("Click a point on X (or Y): its image is joined to it.");
}

fn gt_label(app: &ViewerApp, ui: &mut egui::Ui) {
    ui.label(match &app.gt {
        GroundTruth::None => "ground truth: none (--gt identity|A.vts,B.vts)".to_string(),
        GroundTruth::Identity => "ground truth: identity".to_string(),
        GroundTruth::Lists(a, _) => format!("ground truth: {} listed points", a.len()),
    });
}

fn stable_ui(app: &mut ViewerApp, ui: &mut egui::Ui, ctx: &egui::Context) {
    let Some(c) = app.correspondence.clone() else {
        ui.label("Stable regions compare X with its image on Y: compute the correspondence first.");
        if app.shapes.len() >= 2
            && ui
                .add_enabled(
                    app.job.is_none(),
                    egui::Button::new("Compute the correspondence X → Y"),
                )
                .clicked()
        {
            app.start_correspondence(ctx);
        }
        return;
    };
    // The stability's range, widened to hold ε (the default from Y's spectrum may lie outside).
    let (lo, hi) = c
        .stability
        .iter()
        .fold((app.epsilon, app.epsilon), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if ui
        .add(egui::Slider::new(&mut app.epsilon, lo..=hi).text("ε"))
        .changed()
    {
        app.update_mask();
        if let Some(fi) = app.shapes[0].field_index("stable region") {
            app.shapes[0].show_field(fi);
        }
    }
    let inside: Vec<f64> = c
        .stability
        .iter()
        .copied()
        .filter(|&s| s <= app.epsilon)
        .collect();
    ui.label(format!(
        "S_XY: {:.1} % of X, S̄_XY = {:.3}",
        100.0 * inside.len() as f64 / c.stability.len().max(1) as f64,
        inside.iter().sum::<f64>()
    ));
    ui.horizontal_wrapped(|ui| {
        for name in ["stable region", "stability", "local distortion"] {
            if let Some(fi) = app.shapes[0].field_index(name)
                && ui.button(name).clicked()
            {
                app.shapes[0].show_field(fi);
            }
        }
    });
}

/// Colour bars of the shown fields.
pub fn colorbar_panel(app: &mut ViewerApp, ui: &mut egui::Ui) {
    if !app.shapes.iter().any(|s| s.shown_field().is_some()) {
        return;
    }
    egui::Panel::right("colorbars")
        .default_size(240.0)
        .show(ui, |ui| {
            for (i, s) in app.shapes.iter_mut().enumerate() {
                if s.shown_field().is_some() {
                    ui.label(if i == 0 { "X" } else { "Y" });
                    crate::colorbar::colorbar(ui, s);
                    ui.separator();
                }
            }
        });
}

/// Errors, the file dialog, the screenshot form.
pub fn windows(app: &mut ViewerApp, ctx: &egui::Context) {
    if !app.errors.is_empty() {
        let mut dismiss = false;
        egui::Window::new("Error")
            .collapsible(false)
            .show(ctx, |ui| {
                for e in &app.errors {
                    ui.colored_label(Color32::from_rgb(190, 30, 30), e);
                }
                dismiss = ui.button("Dismiss").clicked();
            });
        if dismiss {
            app.errors.clear();
        }
    }
    if let Some(mut dialog) = app.dialog.take() {
        let (chosen, keep) = dialog.show(ctx);
        if let Some(path) = chosen {
            match dialog.purpose {
                Purpose::Mesh => app.open_mesh(&path),
                Purpose::Fields => app.open_fields(&path),
                Purpose::Distances => app.open_distances(&path, usize::MAX),
            };
        }
        if keep {
            app.dialog = Some(dialog);
        }
    }
    if let Some((mut path, mut w, mut h)) = app.screenshot_form.take() {
        let mut keep = true;
        let mut save = false;
        egui::Window::new("Save screenshot")
            .collapsible(false)
            .show(ctx, |ui| {
                ui.horizontal(|ui| {
                    ui.label("file");
                    ui.text_edit_singleline(&mut path);
                });
                ui.horizontal(|ui| {
                    ui.add(
                        egui::DragValue::new(&mut w)
                            .range(16..=8192)
                            .prefix("width "),
                    );
                    ui.add(
                        egui::DragValue::new(&mut h)
                            .range(16..=8192)
                            .prefix("height "),
                    );
                });
                ui.horizontal(|ui| {
                    save = ui.button("Save").clicked();
                    keep = !ui.button("Cancel").clicked();
                });
            });
        if save {
            if let Err(e) = app.save_screenshot(std::path::Path::new(&path), (w, h)) {
                app.errors.push(format!("{path}: {e:#}"));
            }
            keep = false;
        }
        if keep {
            app.screenshot_form = Some((path, w, h));
        }
    }
}
