//! Viewer benchmark: the 3D view's frame time (the render crate's pass the viewer draws every
//! frame: MSAA, depth, colormap, isolines) at 1280×800 on generated creatures of about 20k and
//! 50k vertices, and the time from a click to its distance field on screen with the CPU engine
//! (solve + upload + one frame), on whatever adapter opens (lavapipe here).
//!
//! `cargo bench -p isoscope-viewer --bench view [-- SIZES]`: SIZES a comma list of vertex counts.

use std::time::Instant;

use glam::Mat4;
use isoscope_mesh::{Topology, shapes};
use isoscope_render::{Colormap, GpuMesh, Headless, Instance, RenderTarget, Style, layout};
use isoscope_viewer::geodesics::LiveEngine;

fn wait(h: &Headless) {
    h.device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: None,
        })
        .expect("poll");
}

fn frame(
    h: &mut Headless,
    target: &RenderTarget,
    camera: &isoscope_render::OrbitCamera,
    inst: &[Instance<'_>],
) {
    h.renderer.draw(&h.device, &h.queue, target, camera, inst);
    wait(h);
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .find(|a| a != "--bench")
        .map(|s| s.split(',').map(|x| x.parse().expect("sizes")).collect())
        .unwrap_or_else(|| vec![20000, 50000]);
    let mut h = Headless::new().expect("an adapter");
    println!(
        "adapter: {} ({:?}), MSAA ×{}",
        h.adapter.name,
        h.adapter.device_type,
        h.renderer.samples()
    );
    println!(
        "| vertices | frame ms (1280×800) | fps | engine set-up ms | click → field ms (median of 9) | of which solve ms |"
    );
    println!("|---|---|---|---|---|---|");
    for target_n in sizes {
        let shape = shapes::creature_with_vertices(target_n, 0.5);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let gpu = GpuMesh::new(&h.device, &shape.mesh);
        let heights: Vec<f32> = shape.mesh.positions.iter().map(|p| p[1] as f32).collect();
        gpu.set_scalars(&h.queue, &heights).unwrap();
        let points = shape
            .mesh
            .positions
            .iter()
            .map(|p| glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
        let camera = layout::framing(layout::bounds(&shape.mesh), points);
        let target = RenderTarget::new(&h.device, (1280, 800), h.renderer.samples());
        let style = Style {
            colormap: Colormap::Viridis,
            range: (-1.0, 1.0),
            isolines: Some(16),
            ..Style::default()
        };
        let inst = [Instance {
            mesh: &gpu,
            model: Mat4::IDENTITY,
            style,
        }];
        frame(&mut h, &target, &camera, &inst); // warm-up
        let frames = 20;
        let t = Instant::now();
        for _ in 0..frames {
            frame(&mut h, &target, &camera, &inst);
        }
        let frame_ms = t.elapsed().as_secs_f64() * 1e3 / frames as f64;
        // Click → field: the engine is built on the first click on a shape, then each click
        // solves one source, uploads the field and draws a frame.
        let t = Instant::now();
        let engine = LiveEngine::new(&shape.mesh, &topo, None).unwrap();
        let setup_ms = t.elapsed().as_secs_f64() * 1e3;
        let (mut total, mut solve) = (Vec::new(), Vec::new());
        for k in 0..9u32 {
            let source = (k as usize * n / 9) as u32;
            let t = Instant::now();
            let field = engine.field(n, &[source]).unwrap();
            solve.push(t.elapsed().as_secs_f64() * 1e3);
            gpu.set_scalars(&h.queue, &field).unwrap();
            frame(&mut h, &target, &camera, &inst);
            total.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "| {n} | {frame_ms:.1} | {:.1} | {setup_ms:.0} | {:.1} | {:.1} |",
            1e3 / frame_ms,
            median(total),
            median(solve)
        );
    }
}
