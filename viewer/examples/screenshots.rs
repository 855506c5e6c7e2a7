//! Renders the README's viewer screenshots — every panel on real shapes — from the shared
//! datasets at run time (the data itself is never stored in the repository):
//!
//! `cargo run --release -p isoscope-viewer --example screenshots -- DATA OUT [CACHE]`
//!
//! DATA is `../shared/data`; OUT the folder for the PNGs (`docs/images`); CACHE an optional
//! folder of distance matrices named `<shape>.npy` (computed when absent). Uses the BCICP
//! 5k-vertex TOSCA wolves (correspondence with the `.vts` ground truth) and FAUST tr_reg_000.

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use isoscope_viewer::compute;
use isoscope_viewer::{Args, Panel, ViewerApp};

fn harness(meshes: &[PathBuf], cache: Option<&Path>, up: &str) -> Harness<'static, ViewerApp> {
    let args = Args {
        meshes: meshes.to_vec(),
        up: up.into(),
        ..Args::default()
    };
    let mut h = Harness::builder()
        .with_size([1280.0, 760.0])
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ViewerApp::new(cc.wgpu_render_state.clone(), &args);
            app.show_timings = false;
            app
        });
    if let Some(dir) = cache {
        for (i, m) in meshes.iter().enumerate() {
            let stem = m.file_stem().unwrap().to_string_lossy();
            let d = dir.join(format!("{stem}.npy"));
            if d.is_file() {
                h.state_mut().open_distances(&d, i);
            }
        }
    }
    h.run_steps(2);
    h
}

fn save(h: &mut Harness<'static, ViewerApp>, out: &Path, name: &str) {
    h.run_steps(3);
    let img = h.render().expect("render");
    let path = out.join(format!("{name}.png"));
    isoscope_render::image::write_png(&path, img.width(), img.height(), img.as_raw()).unwrap();
    println!("wrote {}", path.display());
}

/// Clicks vertex `v` of shape `i` through the app (as a click in the view does).
fn pick(h: &mut Harness<'static, ViewerApp>, i: usize, v: u32) {
    let ctx = egui::Context::default();
    h.state_mut().on_pick(&ctx, i, v, false);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let data = PathBuf::from(args.first().expect("DATA folder"));
    let out = PathBuf::from(args.get(1).expect("OUT folder"));
    let cache = args.get(2).map(PathBuf::from);
    std::fs::create_dir_all(&out).unwrap();
    let tosca = data.join("bcicp5k/tosca");
    let wolves = [tosca.join("wolf0.off"), tosca.join("wolf1.off")];
    let human = [data.join("bcicp5k/faust/tr_reg_000.off")];

    // Geodesics: a distance field with isolines from a point on the wolf's head.
    let mut h = harness(&wolves[..1], cache.as_deref(), "z");
    h.state_mut().geodesic_now(0, vec![0]).unwrap();
    h.state_mut().display.isolines = 20;
    pick(&mut h, 0, 0);
    save(&mut h, &out, "viewer-geodesics");

    // Spectrum and symmetry of a FAUST human.
    let mut h = harness(&human, cache.as_deref(), "y");
    let x = h.state().input(0);
    h.state_mut()
        .run_now(move |p, tx| compute::symmetry(&x, p, tx));
    h.state_mut().panel = Panel::Spectrum;
    h.state_mut().k = 3;
    h.state_mut().show_eigenvector();
    save(&mut h, &out, "viewer-spectrum");
    h.state_mut().panel = Panel::Symmetry;
    if let Some(i) = h.state().shapes[0].field_index("symmetry measure") {
        h.state_mut().shapes[0].show_field(i);
    }
    let hand = (0..h.state().shapes[0].vertex_count() as u32)
        .max_by(|&a, &b| {
            let p = &h.state().shapes[0].mesh.positions;
            p[a as usize][0].total_cmp(&p[b as usize][0])
        })
        .unwrap();
    h.state_mut().panel = Panel::Symmetry;
    pick(&mut h, 0, hand);
    save(&mut h, &out, "viewer-symmetry");

    // Correspondence of two wolf poses, with the BCICP ground truth, and the stable regions.
    let mut h = harness(&wolves, cache.as_deref(), "z");
    let gt = format!(
        "{},{}",
        tosca.join("corres/wolf0.vts").display(),
        tosca.join("corres/wolf1.vts").display()
    );
    h.state_mut().set_ground_truth(&gt).unwrap();
    let (x, y) = (h.state().input(0), h.state().input(1));
    h.state_mut()
        .run_now(move |p, tx| compute::correspondence(&x, &y, p, tx));
    h.state_mut().panel = Panel::Correspondence;
    pick(&mut h, 0, 0);
    save(&mut h, &out, "viewer-correspondence");
    h.state_mut().panel = Panel::Stable;
    if let Some(i) = h.state().shapes[0].field_index("stable region") {
        h.state_mut().shapes[0].show_field(i);
    }
    save(&mut h, &out, "viewer-stable");
}
