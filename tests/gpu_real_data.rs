//! The GPU engine against the CPU engine on a real research mesh (TOSCA wolf0, 4344 vertices).

mod common;

use isoscope::geodesic::{FimOptions, FimSolver};
use isoscope::gpu::{GpuFim, GpuFimOptions, testing};
use isoscope::mesh::{RepairOptions, load};

#[test]
fn gpu_agrees_with_cpu_on_tosca_wolf() {
    let Some(dir) = common::data_dir("tosca") else {
        return;
    };
    let Some(ctx) = testing::context() else {
        return;
    };
    let path = dir.join("wolf0.off");
    let m = load(&path, &RepairOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let n = m.mesh.vertex_count();
    let sources: Vec<u32> = (0..n as u32).step_by(53).collect();
    let cpu = FimSolver::new(&m.mesh, &m.topology, FimOptions::default());
    let (want, _) = cpu.solve_rows(&sources);
    let mut gpu = GpuFim::new(ctx, &cpu, GpuFimOptions::default()).unwrap();
    let (got, _) = gpu.solve_rows(&sources).unwrap();
    let diam = want.iter().copied().fold(0.0f32, f32::max) as f64;
    let (mut max, mut sum) = (0.0f64, 0.0f64);
    for (g, c) in got.iter().zip(&want) {
        assert!(g.is_finite() && c.is_finite());
        let d = (*g as f64 - *c as f64).abs();
        max = max.max(d);
        sum += d;
    }
    let mean = sum / got.len() as f64;
    eprintln!(
        "wolf0 ({n} vertices, {} sources): |GPU − CPU| max {:.2e}, mean {:.2e} × diameter {diam:.2}",
        sources.len(),
        max / diam,
        mean / diam
    );
    assert!(max <= 1e-4 * diam, "max {max} vs diameter {diam}");
    assert!(mean <= 1e-6 * diam, "mean {mean} vs diameter {diam}");
}
