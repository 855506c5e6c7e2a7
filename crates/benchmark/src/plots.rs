//! Plots of a benchmark (plotters), each written as SVG and PNG: the cumulative geodesic-error
//! curves on [0, 0.25] (flips counted and forgiven) and the per-class mean errors as bars. Text
//! in the PNGs uses the Ubuntu Light font bundled with egui, so no system font is needed.

use std::path::Path;

use crate::error::{Error, Result};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::results::CURVE_POINTS;

const SIZE: (u32, u32) = (760, 480);
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// A named curve: (label, share of points within t for t = 0, 0.01, …, 0.25), dashed or not.
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// The shares.
    pub values: Vec<f64>,
    /// Drawn dashed (the flips-counted protocol).
    pub dashed: bool,
}

/// Both plots' chart: f64 on both axes.
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The legend box at `at`, then the drawing flushed.
fn legend_and_present<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    root: &DrawingArea<DB, Shift>,
    at: SeriesLabelPosition,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    chart
        .configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| Error::Plot(e.to_string()))?;
    root.present().map_err(|e| Error::Plot(e.to_string()))?;
    Ok(())
}

fn draw_curves<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    curves: &[Curve],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| Error::Plot(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(52)
        .build_cartesian_2d(0.0f64..0.25f64, 0.0f64..100.0f64)
        .map_err(|e| Error::Plot(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("geodesic error (÷ √area)")
        .y_desc("% of points")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| Error::Plot(e.to_string()))?;
    for (i, c) in curves.iter().enumerate() {
        let color = COLORS[(i / 2) % COLORS.len()];
        let points: Vec<(f64, f64)> = c
            .values
            .iter()
            .enumerate()
            .take(CURVE_POINTS)
            .map(|(k, v)| (k as f64 / 100.0, v * 100.0))
            .collect();
        let style = color.stroke_width(2);
        let series = if c.dashed {
            chart.draw_series(DashedLineSeries::new(points, 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(points, style))
        }
        .map_err(|e| Error::Plot(e.to_string()))?;
        series.label(&c.label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
        });
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::LowerRight)
}

fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    bars: &[(String, f64, f64)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| Error::Plot(e.to_string()))?;
    let top = bars
        .iter()
        .map(|b| b.1.max(b.2))
        .fold(0.0, f64::max)
        .max(1e-3)
        * 1.15;
    let n = bars.len().max(1);
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0f64..n as f64, -top * 0.14..top)
        .map_err(|e| Error::Plot(e.to_string()))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_desc("mean geodesic error (÷ √area)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| Error::Plot(e.to_string()))?;
    // Class names under their bars, in the band below zero.
    let style = TextStyle::from(("sans-serif", 15).into_font()).pos(
        plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        ),
    );
    chart
        .draw_series(
            labels
                .iter()
                .enumerate()
                .map(|(i, l)| Text::new(l.clone(), (i as f64 + 0.5, -top * 0.07), style.clone())),
        )
        .map_err(|e| Error::Plot(e.to_string()))?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (n as f64, 0.0)],
            BLACK,
        )))
        .map_err(|e| Error::Plot(e.to_string()))?;
    for (k, (label, color)) in [("flips counted", COLORS[3]), ("flips forgiven", COLORS[0])]
        .into_iter()
        .enumerate()
    {
        chart
            .draw_series(bars.iter().enumerate().map(|(i, b)| {
                let v = if k == 0 { b.1 } else { b.2 };
                let x0 = i as f64 + 0.12 + k as f64 * 0.38;
                Rectangle::new([(x0, 0.0), (x0 + 0.36, v)], color.filled())
            }))
            .map_err(|e| Error::Plot(e.to_string()))?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
    }
    legend_and_present(&mut chart, &root, SeriesLabelPosition::UpperRight)
}

/// Writes `stem.svg` and `stem.png` (atomically) with `draw`; returns the SVG text.
fn both(
    stem: &Path,
    draw_svg: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
    draw_png: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<String> {
    register_font();
    let mut svg = String::new();
    draw_svg(SVGBackend::with_string(&mut svg, SIZE).into_drawing_area())?;
    isoscope_mesh::io::atomic_write(&stem.with_extension("svg"), |w| w.write_all(svg.as_bytes()))?;
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    draw_png(BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area())?;
    let rgba: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    isoscope_render::image::write_png(&stem.with_extension("png"), SIZE.0, SIZE.1, &rgba)?;
    Ok(svg)
}

/// The cumulative curves plot; returns its SVG.
pub fn curves(stem: &Path, title: &str, curves: &[Curve]) -> Result<String> {
    both(
        stem,
        |a| draw_curves(a, title, curves),
        |a| draw_curves(a, title, curves),
    )
}

/// The per-class bars (class, mean counted, mean forgiven); returns its SVG.
pub fn bars(stem: &Path, title: &str, bars: &[(String, f64, f64)]) -> Result<String> {
    both(
        stem,
        |a| draw_bars(a, title, bars),
        |a| draw_bars(a, title, bars),
    )
}
