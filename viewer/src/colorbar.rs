//! The colour bar of a shown field: the colormap as a gradient with the histogram of the values
//! over it, editable min/max, a symmetric-about-zero option, the colormap choice and a reset.

use egui::{Color32, Rect, Sense, Stroke, Vec2, pos2};
use isoscope_render::Colormap;

use crate::shape::{Coloring, Shape};

/// Draws the colour bar of `shape` (when it shows a field); true when the range or map changed.
pub fn colorbar(ui: &mut egui::Ui, shape: &mut Shape) -> bool {
    let Coloring::Field {
        index,
        mut colormap,
        mut range,
    } = shape.coloring
    else {
        return false;
    };
    let Some(field) = shape.fields.get(index) else {
        return false;
    };
    let before = (colormap, range);
    ui.label(egui::RichText::new(&field.name).strong());
    let width = ui.available_width().clamp(120.0, 260.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(width, 46.0), Sense::hover());
    let painter = ui.painter_at(rect);
    let bar = Rect::from_min_max(pos2(rect.left(), rect.bottom() - 14.0), rect.right_bottom());
    let steps = 64;
    for i in 0..steps {
        let t0 = i as f32 / steps as f32;
        let c = if colormap.is_categorical() {
            colormap.color(((t0 * (range.1 - range.0) + range.0).round()).max(0.0))
        } else {
            colormap.color(t0 + 0.5 / steps as f32)
        };
        let x0 = bar.left() + bar.width() * t0;
        let x1 = bar.left() + bar.width() * (i + 1) as f32 / steps as f32;
        painter.rect_filled(
            Rect::from_min_max(pos2(x0, bar.top()), pos2(x1 + 0.5, bar.bottom())),
            0.0,
            Color32::from_rgb(c[0], c[1], c[2]),
        );
    }
    // Histogram of the values over the colour range.
    let bins = 48;
    let hist = field.histogram(range, bins);
    let peak = hist.iter().copied().max().unwrap_or(1).max(1) as f32;
    let hist_area = Rect::from_min_max(rect.left_top(), pos2(rect.right(), bar.top() - 2.0));
    for (i, &h) in hist.iter().enumerate() {
        let x0 = hist_area.left() + hist_area.width() * i as f32 / bins as f32;
        let x1 = hist_area.left() + hist_area.width() * (i + 1) as f32 / bins as f32;
        let top = hist_area.bottom() - hist_area.height() * (h as f32 / peak).sqrt();
        painter.rect_filled(
            Rect::from_min_max(pos2(x0, top), pos2(x1 - 0.5, hist_area.bottom())),
            0.0,
            Color32::from_gray(110),
        );
    }
    painter.rect_stroke(
        bar,
        0.0,
        Stroke::new(1.0, Color32::from_gray(60)),
        egui::StrokeKind::Inside,
    );
    let (lo, hi) = field.min_max();
    let speed = ((range.1 - range.0).abs() * 0.005).max(1e-6);
    ui.horizontal(|ui| {
        ui.add(
            egui::DragValue::new(&mut range.0)
                .speed(speed)
                .prefix("min "),
        );
        ui.add(
            egui::DragValue::new(&mut range.1)
                .speed(speed)
                .prefix("max "),
        );
    });
    ui.horizontal(|ui| {
        let mut symmetric = range.0 == -range.1;
        if ui.checkbox(&mut symmetric, "symmetric about 0").changed() && symmetric {
            let m = range.0.abs().max(range.1.abs());
            range = (-m, m);
        }
        if ui
            .button("reset")
            .on_hover_text("the field's own range")
            .clicked()
        {
            range = field.default_range();
        }
    });
    egui::ComboBox::new(("colormap", shape.name.as_str(), index), "colormap")
        .selected_text(colormap.name())
        .show_ui(ui, |ui| {
            for c in Colormap::ALL {
                ui.selectable_value(&mut colormap, c, c.name());
            }
        });
    ui.label(format!("values {lo:.4} … {hi:.4}"));
    if (colormap, range) != before {
        shape.coloring = Coloring::Field {
            index,
            colormap,
            range,
        };
        true
    } else {
        false
    }
}
