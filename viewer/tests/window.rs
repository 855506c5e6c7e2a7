//! The real `isoscope-viewer` binary in a real window: started under Xvfb on lavapipe, it loads a
//! mesh with a field, saves a screenshot of its 3D view and exits; the PNG must not be blank.

use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn the_binary_opens_a_window_and_saves_a_screenshot() {
    let has_xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    if !has_xvfb {
        assert!(
            !isoscope_gpu::testing::adapter_required(),
            "xvfb-run is needed in CI (apt-get install xvfb xauth)"
        );
        eprintln!("SKIPPED: no xvfb-run");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A PLY of the mesh with one scalar property (the height), as `isoscope` commands write them.
    let shape = isoscope_mesh::shapes::build("creature", 32, 0.0).unwrap();
    let field: Vec<f32> = shape.mesh.positions.iter().map(|p| p[1] as f32).collect();
    let ply = dir.path().join("fields.ply");
    isoscope_mesh::io::save(
        &ply,
        &shape.mesh,
        &isoscope_mesh::SaveOptions {
            fields: vec![isoscope_mesh::VertexField {
                name: "height".into(),
                values: field,
            }],
            ..Default::default()
        },
    )
    .unwrap();
    let shot = dir.path().join("shot.png");
    let mut child = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x900x24"])
        .arg(env!("CARGO_BIN_EXE_isoscope-viewer"))
        .arg(&ply)
        .arg("--screenshot")
        .arg(&shot)
        .args(["--size", "640x400"])
        .spawn()
        .expect("start xvfb-run");
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the viewer did not exit within 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    assert!(status.success(), "viewer exit status {status}");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0u8; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (640, 400));
    let fraction = isoscope_render::image::non_blank_fraction(&buf[..info.buffer_size()]);
    assert!(fraction > 0.05, "the screenshot is blank ({fraction})");
    // The field was shown: some pixels are far from grey (viridis is saturated).
    let colourful = buf[..info.buffer_size()]
        .chunks_exact(4)
        .filter(|p| p[0].abs_diff(p[1]) > 60 || p[1].abs_diff(p[2]) > 60)
        .count();
    assert!(
        colourful > 1000,
        "no coloured pixels: the field was not shown"
    );
}
