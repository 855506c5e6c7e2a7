//! Distance-matrix benchmark: FIM, the same stencils in fast-marching order (one full march per
//! row), the all-pairs matrix by lane marches with symmetric reuse (the default engine), and
//! Dijkstra, on generated creatures of about 1k, 5k and 20k vertices, with 1 and 2 threads, in the
//! same run.
//! Prints wall time, (source, vertex) pairs/s and ratios against Dijkstra with the same thread
//! count.
//!
//! `cargo bench -p isoscope-geodesic --bench distances [-- SIZES [ROWS]]`: SIZES a comma list of
//! vertex counts (default 1000,5000,20000); for meshes above ROWS vertices (default 6000) FIM,
//! full marches and Dijkstra are timed on ROWS sources — blocks of 64 consecutive vertex ids
//! spread evenly over the mesh, as an all-pairs run batches them — and the all-pairs time is
//! extrapolated linearly (rows are independent), which the output says. The symmetric-reuse
//! matrix is always computed whole (its rows are not independent): its time is measured, never
//! extrapolated, and includes choosing the sweep order and mirroring.

use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver, LANES, dijkstra_rows};
use isoscope_mesh::{Topology, shapes};

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let sizes: Vec<usize> = args
        .first()
        .map(|s| s.split(',').map(|x| x.parse().expect("sizes")).collect())
        .unwrap_or_else(|| vec![1000, 5000, 20000]);
    let max_rows: usize = args
        .get(1)
        .map(|s| s.parse().expect("rows"))
        .unwrap_or(6000);
    println!(
        "| mesh | vertices | rows timed | threads | FIM s (all pairs) | FIM pairs/s | FMM order s | FMM pairs/s | lane marches, reuse s (measured whole) | reuse pairs/s | processings × 8 / n² | Dijkstra s | Dijkstra pairs/s | FIM / Dijkstra | FMM / Dijkstra | reuse / Dijkstra |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for target in sizes {
        let shape = shapes::creature_with_vertices(target, 0.5);
        let topo = Topology::build(&shape.mesh);
        let n = shape.mesh.vertex_count();
        let fim = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
        let sources: Vec<u32> = if n <= max_rows {
            (0..n as u32).collect()
        } else {
            let blocks = max_rows / 64;
            (0..blocks)
                .flat_map(|b| {
                    let start = (b * (n - 64) / blocks.max(1)) as u32;
                    start..start + 64
                })
                .collect()
        };
        let scale = n as f64 / sources.len() as f64;
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let t = Instant::now();
            let (rows, _) = pool.install(|| fim.solve_rows(&sources));
            let fim_s = t.elapsed().as_secs_f64() * scale;
            std::hint::black_box(rows);
            let t = Instant::now();
            let mut rows = vec![0.0f32; sources.len() * n];
            pool.install(|| fim.marching_rows_into(&sources, &mut rows, &|_| {}));
            let fmm_s = t.elapsed().as_secs_f64() * scale;
            std::hint::black_box(rows);
            let t = Instant::now();
            let (m, processed) = pool
                .install(|| fim.marching_all_pairs(&|_| {}))
                .expect("the matrix fits");
            let reuse_s = t.elapsed().as_secs_f64();
            drop(m);
            let t = Instant::now();
            let d = pool.install(|| dijkstra_rows(&shape.mesh, &topo, &sources));
            let dj_s = t.elapsed().as_secs_f64() * scale;
            std::hint::black_box(d);
            let pairs = (n * n) as f64;
            println!(
                "| creature | {n} | {}{} | {threads} | {fim_s:.2} | {:.3e} | {fmm_s:.2} | {:.3e} | {reuse_s:.2} | {:.3e} | {:.3} | {dj_s:.2} | {:.3e} | {:.2}× | {:.2}× | {:.2}× |",
                sources.len(),
                if scale > 1.0 { " (extrapolated)" } else { "" },
                pairs / fim_s,
                pairs / fmm_s,
                pairs / reuse_s,
                (processed * LANES as u64) as f64 / pairs,
                pairs / dj_s,
                fim_s / dj_s,
                fmm_s / dj_s,
                reuse_s / dj_s
            );
        }
    }
}
