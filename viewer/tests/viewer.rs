//! The viewer driven by egui_kittest on the wgpu renderer (lavapipe in CI): snapshots of the
//! field view with its colour bar, the correspondence view and the symmetry view, and
//! interaction tests (a click picks the right vertex, the k slider changes the field, a bad file
//! shows an error and nothing crashes).

use std::path::PathBuf;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use isoscope_viewer::compute;
use isoscope_viewer::{Args, Panel, ViewerApp};

const SIZE: [f32; 2] = [1100.0, 680.0];

fn harness(meshes: &[&str]) -> Option<Harness<'static, ViewerApp>> {
    isoscope_render::testing::headless()?;
    let args = Args {
        meshes: meshes.iter().map(PathBuf::from).collect(),
        ..Args::default()
    };
    let mut h = Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| {
            let mut app = ViewerApp::new(cc.wgpu_render_state.clone(), &args);
            app.show_timings = false;
            app
        });
    h.run_steps(2);
    Some(h)
}

fn snapshot_options() -> egui_kittest::SnapshotOptions {
    // llvmpipe on another CPU may round a few edge pixels differently.
    egui_kittest::SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(2000)
}

#[test]
fn field_with_colour_bar() {
    let Some(mut h) = harness(&["builtin:creature:32"]) else {
        return;
    };
    h.state_mut().geodesic_now(0, vec![0]).unwrap();
    h.state_mut().display.isolines = 12;
    h.run_steps(3);
    let shown = h.state().shapes[0].shown_field().unwrap();
    assert_eq!(shown.name, "geodesic distance");
    assert_eq!(shown.values[0], 0.0);
    h.get_by_label("geodesic distance");
    h.snapshot_options("field_colorbar", &snapshot_options());
}

#[test]
fn correspondence_of_two_poses() {
    let Some(mut h) = harness(&["builtin:creature:32:0", "builtin:creature:32:0.5"]) else {
        return;
    };
    let (x, y) = (h.state().input(0), h.state().input(1));
    h.state_mut().gt = isoscope_viewer::app::GroundTruth::Identity;
    h.state_mut()
        .run_now(move |p, tx| compute::correspondence(&x, &y, p, tx));
    h.state_mut().panel = Panel::Correspondence;
    h.run_steps(3);
    let app = h.state();
    let c = app.correspondence.as_ref().expect("computed");
    assert_eq!(c.map.len(), app.shapes[0].vertex_count());
    let err = app
        .error_field()
        .expect("identity ground truth and Y's distances");
    assert_eq!(err.len(), c.map.len());
    // The creature is mirror-symmetric, so to D_g the mirrored map is as right as the direct
    // one; the meshes' orientation picks the direct one, so the error field (which counts
    // flips) is small too.
    let counted = err.iter().map(|&v| v as f64).sum::<f64>() / err.len() as f64;
    assert!(
        counted < 0.05,
        "pose-to-pose error {counted} (flips counted)"
    );
    let y = &app.shapes[1];
    let dy = y.distances.as_ref().expect("Y's distances");
    let mirror = isoscope_mesh::shapes::build("creature", 32, 0.5)
        .unwrap()
        .symmetry;
    let identity: Vec<u32> = (0..c.map.len() as u32).collect();
    let e = isoscope_analysis::map_error(
        dy.as_slice(),
        y.vertex_count(),
        y.area(),
        &c.map,
        &identity,
        Some(&mirror),
    )
    .unwrap();
    assert!(
        e.mean < 0.05,
        "pose-to-pose error {} (flip forgiven)",
        e.mean
    );
    h.get_by_label_contains("C_XY");
    h.snapshot_options("correspondence", &snapshot_options());
}

#[test]
fn symmetry_partner_is_marked() {
    let Some(mut h) = harness(&["builtin:creature:32"]) else {
        return;
    };
    let x = h.state().input(0);
    h.state_mut()
        .run_now(move |p, tx| compute::symmetry(&x, p, tx));
    h.state_mut().panel = Panel::Symmetry;
    h.run_steps(2);
    let v = front_vertex(h.state(), 0);
    click_vertex(&mut h, 0, v);
    let app = h.state();
    assert_eq!(app.picked, Some((0, v)));
    let partner = app.shapes[0].symmetry.as_ref().unwrap().map[v as usize];
    assert_eq!(app.links.len(), 1);
    assert_eq!(app.links[0].1.vertex, partner);
    h.get_by_label(&format!("s({v}) = {partner}"));
    h.snapshot_options("symmetry", &snapshot_options());
}

/// The vertex of shape `i` nearest the eye: certainly visible, so a click on its projection hits it.
fn front_vertex(app: &ViewerApp, i: usize) -> u32 {
    let eye = app.camera.eye();
    let m = app.models[i];
    let s = &app.shapes[i];
    (0..s.vertex_count())
        .min_by(|&a, &b| {
            let da = m.transform_point3(s.positions[a]).distance(eye);
            let db = m.transform_point3(s.positions[b]).distance(eye);
            da.total_cmp(&db)
        })
        .unwrap() as u32
}

fn click_vertex(h: &mut Harness<'static, ViewerApp>, i: usize, v: u32) {
    let app = h.state();
    let pos = isoscope_viewer::view3d::screen_position(
        &app.camera,
        app.view_rect,
        app.models[i],
        app.shapes[i].positions[v as usize],
    )
    .unwrap();
    h.hover_at(pos);
    h.step();
    for pressed in [true, false] {
        h.event(egui::Event::PointerButton {
            pos,
            button: egui::PointerButton::Primary,
            pressed,
            modifiers: egui::Modifiers::NONE,
        });
        h.step();
    }
    h.run_steps(2);
}

#[test]
fn a_click_picks_the_vertex_under_the_pointer() {
    let Some(mut h) = harness(&["builtin:creature:32"]) else {
        return;
    };
    let v = front_vertex(h.state(), 0);
    click_vertex(&mut h, 0, v);
    assert_eq!(h.state().picked, Some((0, v)));
    // In the Geodesics tab the click also starts the distance field from that vertex.
    for _ in 0..50 {
        if h.state().shapes[0].shown_field().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
    let f = h.state().shapes[0]
        .shown_field()
        .expect("geodesic field shown");
    assert_eq!(f.values[v as usize], 0.0);
    assert_eq!(h.state().sources, vec![v]);
}

#[test]
fn the_k_slider_changes_the_shown_eigenvector() {
    let Some(mut h) = harness(&["builtin:creature:32"]) else {
        return;
    };
    let x = h.state().input(0);
    h.state_mut()
        .run_now(move |p, tx| compute::analyse(&x, p, tx).map(|_| ()));
    h.state_mut().panel = Panel::Spectrum;
    h.run_steps(2);
    let before = h.state().shapes[0].shown_field().unwrap().clone();
    assert_eq!(before.name, "Φ^2");
    h.get_by_role_and_label(Role::Slider, "k")
        .set_value_accesskit(4.0);
    h.run_steps(2);
    let after = h.state().shapes[0].shown_field().unwrap().clone();
    assert_eq!(after.name, "Φ^4");
    assert_ne!(before.values, after.values);
    let phi4 = h.state().shapes[0].spectrum.as_ref().unwrap().vector(3)[0] as f32;
    assert_eq!(after.values[0], phi4);
}

#[test]
fn a_bad_file_shows_an_error_and_nothing_breaks() {
    let Some(mut h) = harness(&["builtin:creature:32"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.off");
    std::fs::write(&bad, "OFF\n3 1 0\n0 0 0\n1 0 0\n").unwrap();
    assert!(!h.state_mut().open_mesh(&bad));
    let fields = dir.path().join("f.npz");
    std::fs::write(&fields, "not a zip").unwrap();
    assert!(!h.state_mut().open_fields(&fields));
    h.run_steps(2);
    h.get_by_label_contains("broken.off");
    h.get_by_label_contains("f.npz");
    assert_eq!(h.state().shapes.len(), 1, "the loaded mesh stays");
    h.get_by_label("Dismiss").click();
    h.run_steps(2);
    assert!(h.state().errors.is_empty());
}
