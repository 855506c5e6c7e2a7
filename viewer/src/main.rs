//! `isoscope-viewer`: the desktop viewer (also started by `isoscope view …`).

use anyhow::Result;
use clap::Parser;
use isoscope_viewer::{Args, ViewerApp};

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    let (w, h) = args.size()?;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("isoscope")
            .with_inner_size([w as f32, h as f32])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "isoscope",
        options,
        Box::new(move |cc| {
            Ok(Box::new(ViewerApp::new(
                cc.wgpu_render_state.clone(),
                &args,
            )))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the viewer could not start: {e}"))
}
