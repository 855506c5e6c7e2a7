//! GPU engine benchmark beside the CPU engine, in the same run: all-pairs distances on generated
//! creatures, printing the adapter, wall time, (source, vertex) pairs/s, the ratio to the CPU FIM
//! (the same discrete problem) and to the default CPU engine (fast marching with symmetric reuse,
//! timed where the CPU computes all rows), and the agreement with the CPU FIM on a sample of rows.
//!
//! `cargo bench -p isoscope-gpu --bench gpu -- [SIZES] [CPU_ROWS]`: SIZES a comma list of vertex
//! counts (default 5000); the GPU always computes all pairs, streaming the rows through (a 50k
//! matrix is 10 GB: rows are checked against the CPU sample and dropped, never held); the CPU
//! engine computes all pairs up to CPU_ROWS vertices (default 6000) and otherwise CPU_ROWS rows
//! spread over the mesh, its all-pairs time extrapolated linearly (which the output says).
//! `ISOSCOPE_GPU_MEMORY_MIB` sets the device budget per batch (default 2 GiB on a GPU). Each
//! kernel the device runs (Jacobi; lanes and sweep where it has subgroups) is timed, so a run on a
//! real GPU says which `GpuKernel::Auto` should pick there; `ISOSCOPE_GPU_KERNELS=sweep,lanes`
//! times only those.

use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_gpu::{AdapterChoice, GpuContext, GpuFim, GpuFimOptions, GpuKernel};
use isoscope_mesh::{Topology, shapes};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let sizes: Vec<usize> = args
        .first()
        .map(|s| s.split(',').map(|x| x.parse().expect("sizes")).collect())
        .unwrap_or_else(|| vec![5000]);
    let cpu_rows: usize = args
        .get(1)
        .map(|s| s.parse().expect("rows"))
        .unwrap_or(6000);
    let ctx = GpuContext::new(AdapterChoice::Any).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let threads = rayon::current_num_threads();
    // ISOSCOPE_GPU_KERNELS=sweep,lanes: time only those kernels.
    let only = std::env::var("ISOSCOPE_GPU_KERNELS").ok();
    println!("adapter: {}", ctx.describe());
    println!(
        "device budget per batch: {} MiB; CPU engine: {threads} threads",
        ctx.memory_budget >> 20
    );
    println!();
    println!(
        "| mesh | vertices | kernel | GPU batch | GPU s (all pairs) | GPU pairs/s | CPU FIM s (all pairs) | CPU rows timed | GPU / CPU FIM time | CPU fmm s (default engine, all pairs) | GPU / CPU fmm time | max abs diff / diameter | mean abs diff / diameter |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for target in sizes {
        let shape = shapes::creature_with_vertices(target, 0.5);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
        // CPU: all rows, or a sample of rows spread over the mesh.
        let sample: Vec<u32> = if n <= cpu_rows {
            (0..n as u32).collect()
        } else {
            (0..cpu_rows).map(|i| (i * n / cpu_rows) as u32).collect()
        };
        let t = Instant::now();
        let (cpu, _) = solver.solve_rows(&sample);
        let cpu_s = t.elapsed().as_secs_f64() * n as f64 / sample.len() as f64;
        // The default CPU engine (fast marching, symmetric reuse), where all rows are timed.
        let fmm_s = (sample.len() == n).then(|| {
            let t = Instant::now();
            let m = solver.marching_all_pairs(&|_| {});
            let s = t.elapsed().as_secs_f64();
            drop(m);
            s
        });
        // Which row of the CPU sample each vertex is, to check GPU rows as they stream by.
        let mut in_sample = vec![usize::MAX; n];
        for (r, &s) in sample.iter().enumerate() {
            in_sample[s as usize] = r;
        }
        let kernels: Vec<GpuKernel> = [GpuKernel::Jacobi, GpuKernel::Lanes, GpuKernel::Sweep]
            .into_iter()
            .filter(|k| k.resolve(&ctx, n).is_ok())
            .filter(|k| {
                only.as_ref()
                    .is_none_or(|o| o.split(',').any(|x| x == k.name()))
            })
            .collect();
        for kernel in kernels {
            let k = kernel.name();
            let options = GpuFimOptions {
                kernel,
                ..Default::default()
            };
            let mut gpu = match GpuFim::new(ctx.clone(), &solver, options) {
                Ok(g) => g,
                Err(e) => {
                    println!("| creature | {n} | {k} | – | error: {e} | | | | | | | | |");
                    continue;
                }
            };
            let all: Vec<u32> = (0..n as u32).collect();
            let (mut max, mut sum, mut count, mut diam) = (0.0f64, 0.0f64, 0usize, 0.0f32);
            let t = Instant::now();
            let stats = gpu.solve_rows_with(&all, |positions, rows| {
                for (&p, row) in positions.iter().zip(rows.chunks_exact(n)) {
                    let r = in_sample[p];
                    if r == usize::MAX {
                        continue;
                    }
                    let want = &cpu[r * n..(r + 1) * n];
                    for (g, c) in row.iter().zip(want) {
                        if c.is_finite() {
                            let d = (*g as f64 - *c as f64).abs();
                            max = max.max(d);
                            sum += d;
                            count += 1;
                            diam = diam.max(*c);
                        }
                    }
                }
                Ok(())
            });
            let gpu_s = t.elapsed().as_secs_f64();
            if let Ok(st) = &stats {
                // Vertex (tile) solves per group and vertex: the mean iterations or sweeps.
                eprintln!(
                    "{k}: longest batch {} iterations, {:.1} tile solves per tile",
                    st.iterations,
                    st.updates as f64 / (n.div_ceil(8) * n) as f64
                );
            }
            match stats {
                Ok(stats) => println!(
                    "| creature | {n} | {k} | {} × {} | {gpu_s:.2} | {:.3e} | {cpu_s:.2} | {}{} | {:.2}× | {} | {} | {:.2e} | {:.2e} |",
                    stats.batches,
                    stats.batch_size,
                    (n * n) as f64 / gpu_s,
                    sample.len(),
                    if sample.len() < n {
                        " (extrapolated)"
                    } else {
                        ""
                    },
                    gpu_s / cpu_s,
                    fmm_s.map_or("–".to_string(), |f| format!("{f:.2}")),
                    fmm_s.map_or("–".to_string(), |f| format!("{:.2}×", gpu_s / f)),
                    max / diam as f64,
                    sum / count.max(1) as f64 / diam as f64,
                ),
                Err(e) => println!("| creature | {n} | {k} | – | error: {e} | | | | | | | | |"),
            }
        }
    }
}
