//! The render pipeline for real, offscreen on whatever adapter there is (lavapipe in CI): the
//! shaders validate, a sphere coloured by height comes out with the colormap's colours where
//! expected, the background stays background, and the PNG is written.

use glam::Mat4;
use isoscope_mesh::shapes::icosphere;
use isoscope_render::{ColorMode, Colormap, GpuMesh, Instance, OrbitCamera, Style, image, layout};

#[test]
fn mesh_shader_validates() {
    let module =
        naga::front::wgsl::parse_str(isoscope_render::renderer::MESH_WGSL).unwrap_or_else(|e| {
            panic!(
                "mesh.wgsl: {}",
                e.emit_to_string(isoscope_render::renderer::MESH_WGSL)
            )
        });
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("mesh.wgsl validates");
}

fn pixel(rgba: &[u8], w: u32, x: u32, y: u32) -> [u8; 3] {
    let i = ((y * w + x) * 4) as usize;
    [rgba[i], rgba[i + 1], rgba[i + 2]]
}

#[test]
fn a_sphere_coloured_by_height() {
    let Some(mut h) = isoscope_render::testing::headless() else {
        return;
    };
    let sphere = icosphere(1.0, 12).mesh;
    let heights: Vec<f32> = sphere.positions.iter().map(|p| p[1] as f32).collect();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sphere.png");
    let style = Style {
        colormap: Colormap::Viridis,
        range: (-1.0, 1.0),
        isolines: Some(8),
        ..Style::default()
    };
    let (w, hgt) = (160, 120);
    let rgba = h
        .render_png(
            &sphere,
            Mat4::IDENTITY,
            Some(&heights),
            style,
            (w, hgt),
            &path,
        )
        .unwrap();
    assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    assert!(
        image::non_blank_fraction(&rgba) > 0.3,
        "the sphere covers the view"
    );
    // Corners are background; the top of the sphere is yellow-green, the bottom purple-blue.
    assert_eq!(pixel(&rgba, w, 0, 0), pixel(&rgba, w, w - 1, hgt - 1));
    let top = pixel(&rgba, w, w / 2, hgt / 2 - 40);
    let bottom = pixel(&rgba, w, w / 2, hgt / 2 + 40);
    assert!(
        top[1] > top[2] && top[0] > 60,
        "top {top:?} should be viridis' high end"
    );
    assert!(
        bottom[2] > bottom[1] && bottom[0] < 120,
        "bottom {bottom:?} should be viridis' low end"
    );
}

#[test]
fn two_meshes_side_by_side_and_plain_colour() {
    let Some(mut h) = isoscope_render::testing::headless() else {
        return;
    };
    let sphere = icosphere(1.0, 6).mesh;
    let a = GpuMesh::new(&h.device, &sphere);
    let b = GpuMesh::new(&h.device, &sphere);
    b.set_colors(&h.queue, &vec![[255, 0, 0]; sphere.vertex_count()])
        .unwrap();
    let bx = layout::bounds(&sphere);
    let (models, (lo, hi)) = layout::side_by_side(&[bx, bx], 0.2);
    let camera = OrbitCamera::fit(lo, hi);
    let plain = Style {
        mode: ColorMode::Plain,
        wireframe: true,
        ..Style::default()
    };
    let red = Style {
        mode: ColorMode::VertexColor,
        ..Style::default()
    };
    let (w, hh) = (200, 100);
    let rgba = h
        .render_rgba(
            &camera,
            &[
                Instance {
                    mesh: &a,
                    model: models[0],
                    style: plain,
                },
                Instance {
                    mesh: &b,
                    model: models[1],
                    style: red,
                },
            ],
            (w, hh),
        )
        .unwrap();
    let size = glam::Vec2::new(w as f32, hh as f32);
    let at = |m: Mat4| {
        let p = camera
            .project(m.transform_point3(glam::Vec3::ZERO), size)
            .unwrap();
        pixel(&rgba, w, p.x as u32, p.y as u32)
    };
    let (left, right) = (at(models[0]), at(models[1]));
    assert!(
        right[0] > 150 && right[1] < 110,
        "right sphere red: {right:?}"
    );
    assert!(left[0].abs_diff(left[1]) < 40, "left sphere grey: {left:?}");
    assert!(
        a.set_scalars(&h.queue, &[0.0; 3]).is_err(),
        "wrong field length refused"
    );
}
