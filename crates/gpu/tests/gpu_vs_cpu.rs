//! The GPU engine against the CPU engine on the same meshes: the same discrete problem, so the
//! same distances up to the convergence tolerance.

mod common;

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_gpu::{GpuFim, GpuFimOptions};
use isoscope_mesh::{Topology, TriMesh, shapes};

/// (max, mean) |GPU − CPU| over all rows, relative to the mesh's bounding-box diagonal.
fn compare(
    ctx: isoscope_gpu::GpuContext,
    mesh: &TriMesh,
    sources: &[u32],
    max_batch: Option<usize>,
) -> (f64, f64, Vec<f32>) {
    let topo = Topology::build(mesh);
    let n = mesh.vertex_count();
    let cpu = FimSolver::new(mesh, &topo, FimOptions::default());
    let (want, _) = cpu.solve_rows(sources);
    let options = GpuFimOptions {
        max_batch,
        ..Default::default()
    };
    let mut gpu = GpuFim::new(ctx, mesh, &topo, options).expect("GPU engine");
    let (got, stats) = gpu.solve_rows(sources).expect("GPU solve");
    eprintln!(
        "{n} vertices, {} sources: {} batches of {}, {} iterations, {} updates ({:.1} per pair)",
        sources.len(),
        stats.batches,
        stats.batch_size,
        stats.iterations,
        stats.updates,
        stats.updates as f64 / (sources.len() * n) as f64
    );
    let bb = mesh.bbox();
    let diag = ((0..3).map(|k| (bb.max[k] - bb.min[k]).powi(2)).sum::<f64>()).sqrt();
    let (mut max, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
    for (g, c) in got.iter().zip(&want) {
        if c.is_infinite() || g.is_infinite() {
            assert_eq!(g.is_infinite(), c.is_infinite(), "reachability differs");
            continue;
        }
        let d = (*g as f64 - *c as f64).abs();
        max = max.max(d);
        sum += d;
        count += 1;
    }
    (max / diag, sum / count.max(1) as f64 / diag, got)
}

#[test]
fn agrees_with_the_cpu_engine_on_the_creature() {
    let Some(ctx) = common::context() else { return };
    let shape = shapes::creature_with_vertices(1000, 0.5);
    let n = shape.mesh.vertex_count() as u32;
    let sources: Vec<u32> = (0..n).step_by(7).collect();
    let (max, mean, _) = compare(ctx, &shape.mesh, &sources, None);
    eprintln!("creature 1k: max {max:.2e}, mean {mean:.2e} × diagonal");
    assert!(max <= 1e-4, "max |GPU − CPU| {max:e} × diagonal");
    assert!(mean <= 1e-6, "mean |GPU − CPU| {mean:e} × diagonal");
}
