//! `isoscope distances`: geodesic distance matrices (all pairs, K farthest-point sources, or a list
//! of sources) to `.npy`, or distance fields from a few vertices to a PLY with scalar properties.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result};
use isoscope::{DistanceEngine, DistanceOptions, GpuKernelChoice};
use isoscope_geodesic::npy::NpyRowWriter;
use isoscope_geodesic::{
    DistanceMatrix, FimOptions, FimSolver, LANES, check_fits, geodesic_fps, matrix_bytes,
};
use isoscope_mesh::io::PlyOptions;
use isoscope_mesh::{LoadedMesh, SaveOptions, VertexField};
use serde::Serialize;

use super::{Context, RepairArgs, UsageError};
use crate::input;

/// The GPU engine's kernel.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuKernelArg {
    /// `sweep` on a software adapter, `jacobi` otherwise.
    Auto,
    /// Whole-batch Jacobi iterations, parallel over every active (vertex, source).
    Jacobi,
    /// A subgroup per 8 sources running the CPU engine's Gauss–Seidel sweeps.
    Lanes,
    /// A subgroup per 8 nearby sources sweeping every vertex in their fast-marching order.
    Sweep,
}

impl From<GpuKernelArg> for GpuKernelChoice {
    fn from(k: GpuKernelArg) -> Self {
        match k {
            GpuKernelArg::Auto => GpuKernelChoice::Auto,
            GpuKernelArg::Jacobi => GpuKernelChoice::Jacobi,
            GpuKernelArg::Lanes => GpuKernelChoice::Lanes,
            GpuKernelArg::Sweep => GpuKernelChoice::Sweep,
        }
    }
}

impl From<Backend> for isoscope::Backend {
    fn from(b: Backend) -> Self {
        match b {
            Backend::Fim => isoscope::Backend::Fim,
            Backend::Fmm => isoscope::Backend::Fmm,
            Backend::Dijkstra => isoscope::Backend::Dijkstra,
            Backend::Gpu => isoscope::Backend::Gpu,
            Backend::Auto => isoscope::Backend::Auto,
        }
    }
}

/// The geodesic engine.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Fast Iterative Method, batched over sources (accurate; the GPU engine's reference).
    Fim,
    /// The FIM stencils and local solver in fast-marching order, one source at a time (as
    /// accurate as `fim` on every mesh measured, and faster on the CPU; all pairs reuse symmetry:
    /// each pair from one march, the matrix exactly symmetric).
    Fmm,
    /// Dijkstra on the edge graph (fast, biased upward).
    Dijkstra,
    /// The FIM on the GPU (WGSL compute shaders through Vulkan): a real GPU when present,
    /// otherwise a software adapter (lavapipe, much slower than the CPU engine).
    Gpu,
    /// `gpu` on a real (hardware) GPU when one opens, otherwise `fmm` on the CPU, with a warning;
    /// a GPU failure mid-run (device lost, out of memory) falls back to `fmm` as well.
    Auto,
}

/// Arguments of `isoscope distances`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input mesh (or builtin:NAME[:RES[:POSE]]).
    mesh: PathBuf,
    /// Output: `.npy` for a matrix, `.ply` with `--from` for distance fields.
    #[arg(short, long)]
    output: PathBuf,
    /// Engine.
    #[arg(long, value_enum, default_value_t = Backend::Fmm)]
    backend: Backend,
    /// Rows: `all` (n×n), a number K (K×n from K geodesic farthest-point samples), or a file of
    /// 0-based vertex ids, one per line.
    #[arg(long, default_value = "all", conflicts_with = "from")]
    sources: String,
    /// Distance fields from these vertices (comma-separated ids), written as PLY scalars `dist_<id>`.
    #[arg(long, value_delimiter = ',')]
    from: Vec<u32>,
    /// Replace the (square) matrix by (D + Dᵀ)/2 and report its asymmetry (`fmm` all pairs are
    /// exactly symmetric already: nothing to do; use `--backend fim` for the averaged matrix).
    #[arg(long)]
    symmetrize: bool,
    /// Write rows to disk as they are computed instead of holding the matrix in memory (with
    /// `--symmetrize`, the file is then symmetrised in tiles before it is moved into place).
    #[arg(long)]
    stream: bool,
    /// GPU backends: at most this many sources per batch (default: as many as the device's
    /// binding size and memory budget allow).
    #[arg(long)]
    gpu_batch: Option<usize>,
    /// GPU backends: the kernel (`auto`: `sweep` on a software adapter such as lavapipe, where it
    /// is the fastest by far, `jacobi` on a GPU).
    #[arg(long, value_enum, default_value_t = GpuKernelArg::Auto)]
    gpu_kernel: GpuKernelArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    repair: RepairArgs,
}

#[derive(Serialize)]
struct Summary {
    mesh: String,
    output: String,
    backend: Backend,
    /// The engine that computed the rows (`fim` where `auto` fell back, the adapter for `gpu`).
    engine: String,
    rows: usize,
    cols: usize,
    threads: usize,
    seconds: f64,
    pairs_per_second: f64,
    max_asymmetry: Option<f32>,
    mean_asymmetry: Option<f64>,
    /// All pairs by fast marching with symmetric reuse: each pair from one march, so the matrix
    /// is exactly symmetric and `--symmetrize` has nothing to average.
    symmetric_reuse: bool,
}

fn parse_sources(spec: &str, mesh: &LoadedMesh, solver: &FimSolver) -> Result<Vec<u32>> {
    let n = mesh.mesh.vertex_count();
    if spec == "all" {
        return Ok((0..n as u32).collect());
    }
    if let Ok(k) = spec.parse::<usize>() {
        if k == 0 {
            return Err(UsageError("--sources 0: ask for at least one source".into()).into());
        }
        return Ok(geodesic_fps(solver, k.min(n), 0));
    }
    let path = Path::new(spec);
    let text = std::fs::read_to_string(path).map_err(|e| {
        UsageError(format!(
            "--sources {spec}: not `all`, a count, or a readable file ({e})"
        ))
    })?;
    let mut ids = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.split('#').next().unwrap_or("").trim();
        if t.is_empty() {
            continue;
        }
        let v: u64 = t.parse().map_err(|_| {
            UsageError(format!(
                "{}:{}: expected a vertex id, found {t:?}",
                path.display(),
                i + 1
            ))
        })?;
        if v >= n as u64 {
            return Err(UsageError(format!(
                "{}:{}: vertex id {v} out of range (the mesh has {n} vertices)",
                path.display(),
                i + 1
            ))
            .into());
        }
        ids.push(v as u32);
    }
    if ids.is_empty() {
        return Err(UsageError(format!("{}: no vertex ids", path.display())).into());
    }
    Ok(ids)
}

/// Runs `isoscope distances`.
pub fn run(args: Args, ctx: &Context) -> Result<()> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        return Err(UsageError("--threads 0: at least one thread".into()).into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("thread pool")?;
    pool.install(|| run_in_pool(&args, ctx, threads))
}

fn run_in_pool(args: &Args, ctx: &Context, threads: usize) -> Result<()> {
    let want_ply = !args.from.is_empty();
    let ext = args
        .output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if want_ply && ext != "ply" {
        return Err(
            UsageError("--from writes distance fields: the output must be a .ply".into()).into(),
        );
    }
    if !want_ply && ext != "npy" {
        return Err(UsageError(
            "a distance matrix is written as .npy (or use --from V -o field.ply)".into(),
        )
        .into());
    }
    let m = input::load(&args.mesh, &args.repair.options())?;
    let n = m.mesh.vertex_count();
    let solver = FimSolver::new(&m.mesh, &m.topology, FimOptions::default());

    if want_ply {
        if let Some(&v) = args.from.iter().find(|&&v| v as usize >= n) {
            return Err(UsageError(format!(
                "--from {v}: out of range (the mesh has {n} vertices)"
            ))
            .into());
        }
        let mut engine = open_engine(args, &m, &solver)?;
        let rows = engine.rows(&args.from, &|_| {})?;
        let fields = args
            .from
            .iter()
            .zip(rows.chunks_exact(n))
            .map(|(v, r)| VertexField {
                name: format!("dist_{v}"),
                values: r.to_vec(),
            })
            .collect();
        let opts = SaveOptions {
            fields,
            ply: PlyOptions {
                ascii: false,
                double: false,
            },
            ..Default::default()
        };
        isoscope_mesh::save(&args.output, &m.mesh, &opts)?;
        if !ctx.quiet {
            eprintln!(
                "wrote {} ({} distance fields on {n} vertices)",
                args.output.display(),
                args.from.len()
            );
        }
        return Ok(());
    }

    let sources = parse_sources(&args.sources, &m, &solver)?;
    let rows = sources.len();
    if args.symmetrize && rows != n {
        return Err(UsageError("--symmetrize needs all pairs (--sources all)".into()).into());
    }
    let mut engine = open_engine(args, &m, &solver)?;
    // Memory: the matrix (unless streamed) plus one block of rows per worker (CPU) or a few
    // batches of rows in flight (GPU).
    let block_rows = engine.block_rows(threads).min(rows).max(1);
    let working = matrix_bytes(block_rows, n) + 64 * n as u64 * LANES as u64 * threads as u64;
    if args.stream {
        check_fits(0, 0, working)?;
    } else {
        check_fits(rows, n, working)?;
    }
    tracing::info!(
        rows,
        cols = n,
        mib = matrix_bytes(rows, n) >> 20,
        "distance matrix"
    );

    let pb = crate::progress::rows_bar(rows as u64, ctx.quiet || args.json);
    let start = Instant::now();
    let tick = |k: usize| pb.inc(k as u64);
    let mut asym = None;
    // `fmm` all pairs: symmetric reuse, in memory or streamed (then mirrored in the file).
    let reuse = engine
        .symmetric_reuse()
        .filter(|_| rows == n && is_identity(&sources));
    if let Some(solver) = reuse {
        if args.stream {
            // Groups of sources marched together, their rows written where they belong.
            let plan = solver.sweep_plan();
            let mut w = NpyRowWriter::create(&args.output, rows, n)?;
            let groups_per_block = block_rows.div_ceil(LANES).max(1);
            let mut block = vec![0.0f32; groups_per_block * LANES * n];
            for groups in plan.groups.chunks(groups_per_block) {
                let count: usize = groups.iter().map(Vec::len).sum();
                let out = &mut block[..count * n];
                solver.lane_rows_reusing(&plan, groups, out, &tick);
                for (&s, row) in groups.iter().flatten().zip(out.chunks_exact(n)) {
                    w.write_row(s as usize, row)?;
                }
            }
            let out = args.output.clone();
            w.finish_with(|f, offset| {
                isoscope_geodesic::npy::mirror_file_by_rank(&out, f, offset, n, 2048, &plan.rank)
            })?;
        } else {
            let (d, _) = solver.marching_all_pairs(&tick)?;
            d.write_npy(&args.output)?;
        }
    } else if args.stream {
        let mut w = NpyRowWriter::create(&args.output, rows, n)?;
        engine.stream(&sources, block_rows, &tick, &mut |row, values| {
            Ok(w.write_row(row, values)?)
        })?;
        if args.symmetrize {
            let out = args.output.clone();
            asym = Some(w.finish_with(|f, offset| {
                isoscope_geodesic::npy::symmetrize_file(&out, f, offset, n, 2048)
            })?);
        } else {
            w.finish()?;
        }
    } else {
        let data = engine.rows(&sources, &tick)?;
        let mut d = DistanceMatrix::from_rows(rows, n, data);
        if args.symmetrize {
            asym = Some(d.symmetrize());
        }
        d.write_npy(&args.output)?;
    }
    pb.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let summary = Summary {
        mesh: m.path.display().to_string(),
        output: args.output.display().to_string(),
        backend: args.backend,
        engine: engine.describe(),
        rows,
        cols: n,
        threads,
        seconds: secs,
        pairs_per_second: (rows * n) as f64 / secs.max(1e-9),
        max_asymmetry: asym.map(|a| a.max_abs),
        mean_asymmetry: asym.map(|a| a.mean_abs),
        symmetric_reuse: reuse.is_some(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else if !ctx.quiet {
        eprintln!(
            "wrote {} ({rows}×{n} float32, {}, {:.2} s, {:.3e} pairs/s, {threads} threads{})",
            summary.output,
            summary.engine,
            secs,
            summary.pairs_per_second,
            if reuse.is_some() {
                ", exactly symmetric: each pair from one march".to_string()
            } else {
                asym.map(|a| format!(", asymmetry max {:.3e} mean {:.3e}", a.max_abs, a.mean_abs))
                    .unwrap_or_default()
            }
        );
    }
    Ok(())
}

/// The engine of the arguments for mesh `m`; a GPU that does not open is named as the flag.
fn open_engine<'a>(
    args: &Args,
    m: &'a LoadedMesh,
    solver: &'a FimSolver,
) -> Result<DistanceEngine<'a>> {
    DistanceEngine::open(&distance_options(args), &m.mesh, &m.topology, solver).map_err(|e| match e
    {
        isoscope::Error::Gpu(g) => anyhow::anyhow!("--backend gpu: {g}"),
        e => e.into(),
    })
}

/// The engine settings of the arguments.
fn distance_options(args: &Args) -> DistanceOptions {
    DistanceOptions {
        backend: args.backend.into(),
        gpu_batch: args.gpu_batch,
        gpu_kernel: args.gpu_kernel.into(),
    }
}

/// Whether `sources` is 0, 1, …, len − 1.
fn is_identity(sources: &[u32]) -> bool {
    sources.iter().enumerate().all(|(i, &s)| s as usize == i)
}
