//! The GPU engine against the CPU engine on the same meshes: they solve the same discrete problem,
//! so they agree to the convergence tolerance; and the GPU result does not depend on the batch.
//! Every check runs every kernel (Jacobi, and lanes and sweep where the device has subgroups:
//! lavapipe does, and both are required there).

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_gpu::{GpuContext, GpuFim, GpuFimOptions, GpuKernel, testing};
use isoscope_mesh::{Topology, TriMesh, shapes};

/// The kernels to test on `ctx`: every one that runs there; on a software adapter (lavapipe) the
/// subgroup kernels must.
fn kernels(ctx: &GpuContext) -> Vec<GpuKernel> {
    let mut out = vec![GpuKernel::Jacobi];
    for k in [GpuKernel::Lanes, GpuKernel::Sweep] {
        let runs = k.resolve(ctx, 5000).is_ok();
        assert!(
            runs || !ctx.is_software(),
            "the {} kernel should run on {}",
            k.name(),
            ctx.describe()
        );
        if runs {
            out.push(k);
        }
    }
    out
}

/// GPU rows for `sources` by `kernel` with at most `max_batch` sources per batch.
fn gpu_rows(
    ctx: &GpuContext,
    mesh: &TriMesh,
    sources: &[u32],
    kernel: GpuKernel,
    max_batch: Option<usize>,
) -> Vec<f32> {
    gpu_rows_with(
        ctx,
        mesh,
        sources,
        GpuFimOptions {
            max_batch,
            kernel,
            ..Default::default()
        },
    )
}

fn gpu_rows_with(
    ctx: &GpuContext,
    mesh: &TriMesh,
    sources: &[u32],
    options: GpuFimOptions,
) -> Vec<f32> {
    let topo = Topology::build(mesh);
    let mut gpu = GpuFim::for_mesh(ctx.clone(), mesh, &topo, options).expect("GPU engine");
    assert_eq!(gpu.kernel(), options.kernel);
    let (rows, stats) = gpu.solve_rows(sources).expect("GPU solve");
    eprintln!(
        "  GPU {}: {} vertices, {} sources, {} batches of {}, {} iterations, {:.1} updates per pair",
        options.kernel.name(),
        mesh.vertex_count(),
        sources.len(),
        stats.batches,
        stats.batch_size,
        stats.iterations,
        stats.updates as f64 / (sources.len() * mesh.vertex_count()).max(1) as f64
    );
    rows
}

fn cpu_rows(mesh: &TriMesh, sources: &[u32]) -> Vec<f32> {
    let topo = Topology::build(mesh);
    FimSolver::new(mesh, &topo, FimOptions::default())
        .solve_rows(sources)
        .0
}

/// (max, mean) |a − b| over pairs both reach, relative to `scale`; reachability must match.
fn difference(a: &[f32], b: &[f32], scale: f64) -> (f64, f64) {
    assert_eq!(a.len(), b.len());
    let (mut max, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(x.is_finite(), y.is_finite(), "pair {i}: {x} vs {y}");
        if x.is_finite() {
            let d = (*x as f64 - *y as f64).abs();
            max = max.max(d);
            sum += d;
            count += 1;
        }
    }
    (max / scale, sum / count.max(1) as f64 / scale)
}

/// The geodesic diameter as the engines see it: the largest finite distance computed.
fn diameter(rows: &[f32]) -> f64 {
    rows.iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0f32, f32::max) as f64
}

fn check_agreement(name: &str, mesh: &TriMesh, sources: &[u32]) {
    let Some(ctx) = testing::context() else {
        return;
    };
    let want = cpu_rows(mesh, sources);
    let diam = diameter(&want);
    for kernel in kernels(&ctx) {
        let got = gpu_rows(&ctx, mesh, sources, kernel, None);
        let (max, mean) = difference(&got, &want, diam);
        let k = kernel.name();
        eprintln!("{name}, {k}: |GPU − CPU| max {max:.2e}, mean {mean:.2e} × diameter {diam:.3}");
        assert!(
            max <= 1e-4,
            "{name}, {k}: max |GPU − CPU| = {max:e} × diameter"
        );
        assert!(
            mean <= 1e-6,
            "{name}, {k}: mean |GPU − CPU| = {mean:e} × diameter"
        );
    }
}

#[test]
fn agrees_with_the_cpu_engine_on_the_creature_1k() {
    let shape = shapes::creature_with_vertices(1000, 0.5);
    let n = shape.mesh.vertex_count() as u32;
    let sources: Vec<u32> = (0..n).step_by(5).collect();
    check_agreement("creature 1k", &shape.mesh, &sources);
}

#[test]
fn agrees_with_the_cpu_engine_on_the_creature_5k() {
    let shape = shapes::creature_with_vertices(5000, 1.0);
    let n = shape.mesh.vertex_count() as u32;
    let sources: Vec<u32> = (0..n).step_by(41).collect();
    check_agreement("creature 5k (pose 1)", &shape.mesh, &sources);
}

#[test]
fn agrees_on_a_torus_and_an_open_plane_with_sources_on_the_boundary() {
    let torus = shapes::torus(1.0, 0.35, 40);
    let n = torus.mesh.vertex_count() as u32;
    check_agreement("torus", &torus.mesh, &[0, 1, n / 3, n - 1]);
    // Plane vertices are numbered row by row: corners, edge midpoints, the last vertex.
    let cells = 30u32;
    let plane = shapes::plane(2.0, cells as usize);
    let side = cells + 1;
    let n = plane.mesh.vertex_count() as u32;
    assert_eq!(n, side * side);
    let boundary = [
        0,
        cells,
        side * cells,
        n - 1,
        cells / 2,
        side * (cells / 2),
        n / 2,
    ];
    check_agreement("plane", &plane.mesh, &boundary);
}

#[test]
fn results_do_not_depend_on_the_batch_size() {
    let Some(ctx) = testing::context() else {
        return;
    };
    let shape = shapes::creature_with_vertices(1000, 0.0);
    let n = shape.mesh.vertex_count() as u32;
    let sources: Vec<u32> = (0..n).step_by(23).chain([n - 1, 0]).collect();
    for kernel in kernels(&ctx) {
        let all = gpu_rows(&ctx, &shape.mesh, &sources, kernel, None);
        for batch in [1, 7, 16] {
            let split = gpu_rows(&ctx, &shape.mesh, &sources, kernel, Some(batch));
            assert!(
                all.iter()
                    .zip(&split)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "{}: batches of {batch} differ from one batch",
                kernel.name()
            );
        }
    }
}

#[test]
fn lanes_results_do_not_depend_on_where_groups_pause() {
    // A group pauses when it has spent its loop budget and resumes in the next dispatch; a budget
    // of a few hundred trips pauses it hundreds of times, mid-sweep and mid-readers.
    results_do_not_depend_on_where_groups_pause(GpuKernel::Lanes);
}

#[test]
fn sweep_results_do_not_depend_on_where_groups_pause() {
    // The sweep kernel pauses at vertex boundaries, mid-sweep.
    results_do_not_depend_on_where_groups_pause(GpuKernel::Sweep);
}

fn results_do_not_depend_on_where_groups_pause(kernel: GpuKernel) {
    let Some(ctx) = testing::context() else {
        return;
    };
    if !kernels(&ctx).contains(&kernel) {
        return;
    }
    let shape = shapes::creature_with_vertices(1000, 0.5);
    let n = shape.mesh.vertex_count() as u32;
    let sources: Vec<u32> = (0..n).step_by(37).collect();
    let options = GpuFimOptions {
        kernel,
        ..Default::default()
    };
    let whole = gpu_rows_with(&ctx, &shape.mesh, &sources, options);
    for budget in [300, 4000] {
        let paused = gpu_rows_with(
            &ctx,
            &shape.mesh,
            &sources,
            GpuFimOptions {
                loop_budget: Some(budget),
                ..options
            },
        );
        assert!(
            whole
                .iter()
                .zip(&paused)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{}: a budget of {budget} loop trips changes the result",
            kernel.name()
        );
    }
}

#[test]
fn lanes_loops_cut_short_by_llvmpipe_are_an_error_not_wrong_rows() {
    loops_cut_short_by_llvmpipe_are_an_error_not_wrong_rows(GpuKernel::Lanes);
}

#[test]
fn sweep_loops_cut_short_by_llvmpipe_are_an_error_not_wrong_rows() {
    loops_cut_short_by_llvmpipe_are_an_error_not_wrong_rows(GpuKernel::Sweep);
}

fn loops_cut_short_by_llvmpipe_are_an_error_not_wrong_rows(kernel: GpuKernel) {
    let Some(ctx) = testing::context() else {
        return;
    };
    if !ctx.info.driver.contains("llvmpipe") || !kernels(&ctx).contains(&kernel) {
        return;
    }
    // llvmpipe ends an invocation's loops after 65,535 trips in all; a budget far beyond that
    // lets a 5k group run into the limit, which the kernel must report.
    let shape = shapes::creature_with_vertices(5000, 0.5);
    let topo = Topology::build(&shape.mesh);
    let options = GpuFimOptions {
        kernel,
        loop_budget: Some(10_000_000),
        ..Default::default()
    };
    let mut gpu = GpuFim::for_mesh(ctx, &shape.mesh, &topo, options).unwrap();
    let err = gpu
        .solve_rows(&[0, 1000, 2000, 3000])
        .unwrap_err()
        .to_string();
    assert!(err.contains("cut short"), "{}: {err}", kernel.name());
}

#[test]
fn disconnected_components_are_infinite_in_both_engines() {
    // Two spheres side by side in one mesh: distances across them are +inf in both engines.
    let a = shapes::icosphere(1.0, 6).mesh;
    let na = a.vertex_count() as u32;
    let mut positions = a.positions.clone();
    positions.extend(a.positions.iter().map(|p| [p[0] + 3.0, p[1], p[2]]));
    let mut triangles = a.triangles.clone();
    triangles.extend(a.triangles.iter().map(|t| t.map(|v| v + na)));
    let mesh = TriMesh::new(positions, triangles);
    let sources = [0, na - 1, na, 2 * na - 1];
    let want = cpu_rows(&mesh, &sources);
    check_agreement("two spheres", &mesh, &sources);
    let n = mesh.vertex_count();
    for (r, &s) in sources.iter().enumerate() {
        let row = &want[r * n..(r + 1) * n];
        let own = if s < na {
            0..na as usize
        } else {
            na as usize..n
        };
        for (v, d) in row.iter().enumerate() {
            assert_eq!(
                d.is_finite(),
                own.contains(&v),
                "source {s}, vertex {v}: {d}"
            );
        }
    }
}

#[test]
fn out_of_range_sources_are_an_error() {
    let Some(ctx) = testing::context() else {
        return;
    };
    let shape = shapes::icosphere(1.0, 3);
    let topo = Topology::build(&shape.mesh);
    let mut gpu = GpuFim::for_mesh(ctx, &shape.mesh, &topo, GpuFimOptions::default()).unwrap();
    let n = shape.mesh.vertex_count() as u32;
    let err = gpu.solve_rows(&[0, n]).unwrap_err().to_string();
    assert!(err.contains(&n.to_string()), "{err}");
}

#[test]
fn sweep_rows_depend_on_the_other_sources_only_within_the_tolerance() {
    // A sweep group's lanes share its ordering and its stop, so a row can differ (by less than
    // the convergence tolerance) with the sources it is solved beside; alone or among many, it
    // agrees with the CPU engine all the same.
    let Some(ctx) = testing::context() else {
        return;
    };
    if !kernels(&ctx).contains(&GpuKernel::Sweep) {
        return;
    }
    let shape = shapes::creature_with_vertices(1000, 0.5);
    let n = shape.mesh.vertex_count() as u32;
    let many: Vec<u32> = (0..n).step_by(3).collect();
    let all = gpu_rows(&ctx, &shape.mesh, &many, GpuKernel::Sweep, None);
    let diam = diameter(&all);
    for (i, &s) in many.iter().enumerate().step_by(40) {
        let alone = gpu_rows(&ctx, &shape.mesh, &[s], GpuKernel::Sweep, None);
        let row = &all[i * n as usize..(i + 1) * n as usize];
        let (max, _) = difference(&alone, row, diam);
        assert!(
            max <= 1e-5,
            "source {s}: alone and among {} differ by {max:e} × diameter",
            many.len()
        );
    }
}
