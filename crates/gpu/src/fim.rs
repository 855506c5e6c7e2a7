//! Batched multi-source FIM on the GPU, rows streamed to the host: the driver shared by the three
//! kernels.
//!
//! # Scheme
//! The CPU engine's discrete problem ([`isoscope_geodesic::FimSolver::tables`]: the same stencils
//! with obtuse corners unfolded, the same local solver, the same per-vertex tolerance), solved
//! for a batch of sources at once. Sources are ordered so that each run of [`LANES`] is close on
//! the mesh (breadth-first searches over the stencil graph, seeded in the CPU engine's locality
//! order) and cut into groups of [`LANES`]; a *tile* is (group, vertex) and holds that vertex's 8
//! distances side by side, so 8 consecutive invocations share one vertex, its stencils and 32
//! contiguous bytes — the GPU form of the CPU engine's struct-of-arrays lanes (coalesced on a GPU,
//! one 256-bit vector on lavapipe). Three kernels iterate on that layout ([`GpuKernel`]):
//!
//! - `crate::jacobi` (`shaders/fim.wgsl`): every active (tile, lane) of the whole batch
//!   re-solved in parallel from the values of the last iteration, the active list rebuilt on the
//!   device, three dispatches per iteration — parallel over the whole batch, for GPUs;
//! - `crate::lanes` (`shaders/fim_lanes.wgsl`): one subgroup per group of 8 sources runs the
//!   CPU engine's Gauss–Seidel active-list sweeps in lock step — fewer solves, no atomics; twice
//!   as fast as Jacobi on lavapipe;
//! - `crate::sweep` (`shaders/fim_sweep.wgsl`): one subgroup per group of 8 nearby sources
//!   re-solves every vertex, in the group's fast-marching order, until a sweep changes nothing —
//!   no active list at all; on lavapipe (measured in `benches/gpu.rs`) 5× faster than `lanes` and
//!   the default on software adapters.
//!
//! In Jacobi and lanes a lane's values depend only on its own source, so results are the same for
//! every batch size and grouping. In the sweep kernel a lane shares its group's ordering and stop,
//! so a row can differ, within the convergence tolerance, with the sources requested beside it;
//! groups are whole whatever the batch size, so for one request the rows do not depend on it.
//!
//! Convergence is read back every few iterations only: the host submits chunks of iterations,
//! keeps the next chunk queued while it reads the control words of the previous one (a converged
//! batch runs its queued chunk as empty dispatches), and adapts the chunk length so a submission
//! stays far below a desktop watchdog (about 2 s).
//!
//! Streaming: when a batch has converged its distances are copied into one of two host-visible
//! staging buffers, and the next batch starts on the GPU before the host maps the staging buffer
//! and hands the rows to the caller. Host memory is two batches of rows.
//!
//! Memory: per pair on the device, the distance and the kernel's bookkeeping (Jacobi: 10 bytes in
//! all; lanes: 5; sweep: 5, in textures), plus 8 of host-visible staging; batches are sized so
//! that every buffer fits one storage binding (`max_storage_buffer_binding_size`: 128 MiB on
//! lavapipe) and the device budget.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver, StencilTables, local_solver::UNREACHED};
use isoscope_mesh::{Topology, TriMesh};

use crate::buffers::buffer;
use crate::device::GpuContext;
use crate::error::{GpuError, Result};
use crate::grouping::StencilGraph;
use crate::jacobi::{self, Jacobi};
use crate::lanes::{self, Lanes};
use crate::sweep::{self, Sweep};

pub use crate::jacobi::FIM_WGSL;
pub use crate::lanes::FIM_LANES_WGSL;
pub use crate::sweep::FIM_SWEEP_WGSL;

/// Sources per tile: the lanes that share a vertex.
pub const LANES: usize = 8;
/// Host-visible staging bytes per pair (two batches of rows).
pub const STAGING_BYTES_PER_PAIR: u64 = 8;

pub(crate) const WORKGROUP: u32 = 64;
pub(crate) const MAX_GROUPS_X: u32 = 65535;
/// Control words read back (see each kernel's `CTRL_*`).
pub(crate) const CTRL_WORDS: usize = 8;

/// Which kernel iterates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GpuKernel {
    /// The sweep kernel on a software adapter where it is supported, the Jacobi kernel otherwise.
    #[default]
    Auto,
    /// Whole-batch Jacobi iterations (`crate::jacobi`).
    Jacobi,
    /// A subgroup per group of sources, Gauss–Seidel sweeps (`crate::lanes`); an error where
    /// the device lacks subgroup operations.
    Lanes,
    /// A subgroup per group of nearby sources, sweeps over every vertex in the group's
    /// fast-marching order (`crate::sweep`); an error where the device lacks subgroup
    /// operations.
    Sweep,
}

impl GpuKernel {
    /// The kernel this choice runs on `ctx` for `n` vertices.
    pub fn resolve(self, ctx: &GpuContext, n: usize) -> Result<GpuKernel> {
        match self {
            GpuKernel::Auto => Ok(
                if ctx.is_software() && sweep::unsupported(ctx, n).is_none() {
                    GpuKernel::Sweep
                } else {
                    GpuKernel::Jacobi
                },
            ),
            GpuKernel::Lanes => match lanes::unsupported(ctx, n) {
                Some(why) => Err(GpuError::Wgpu(format!(
                    "the lanes kernel cannot run: {why}"
                ))),
                None => Ok(GpuKernel::Lanes),
            },
            GpuKernel::Sweep => match sweep::unsupported(ctx, n) {
                Some(why) => Err(GpuError::Wgpu(format!(
                    "the sweep kernel cannot run: {why}"
                ))),
                None => Ok(GpuKernel::Sweep),
            },
            k => Ok(k),
        }
    }

    /// Device bytes per (source, vertex) pair of a batch.
    pub fn device_bytes_per_pair(self) -> u64 {
        4 + match self {
            GpuKernel::Lanes => lanes::EXTRA_BYTES_PER_PAIR,
            GpuKernel::Sweep => sweep::EXTRA_BYTES_PER_PAIR,
            _ => jacobi::EXTRA_BYTES_PER_PAIR,
        }
    }

    /// Its name, as the CLI and benchmarks print it.
    pub fn name(self) -> &'static str {
        match self {
            GpuKernel::Auto => "auto",
            GpuKernel::Jacobi => "jacobi",
            GpuKernel::Lanes => "lanes",
            GpuKernel::Sweep => "sweep",
        }
    }
}

/// Options of the GPU engine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpuFimOptions {
    /// The discrete problem (tolerance, obtuse unfolding); the local solver is always the CPU
    /// engine's default (virtual source with edge fallback).
    pub fim: FimOptions,
    /// Largest number of sources per batch (`None`: as many as the device allows).
    pub max_batch: Option<usize>,
    /// Largest number of pairs per batch, which bounds the work of one dispatch.
    pub max_pairs: u64,
    /// Target wall time of one submission of iterations, in seconds.
    pub submit_target_s: f64,
    /// Which kernel iterates.
    pub kernel: GpuKernel,
    /// Loop trips a group of the lanes kernel spends per dispatch before it pauses (`None`: the
    /// most llvmpipe allows, with a margin; see `crate::lanes::LOOP_TRIPS`). A larger budget
    /// fits devices without llvmpipe's limit; on llvmpipe it ends in an error, not wrong rows.
    pub loop_budget: Option<u32>,
}

impl Default for GpuFimOptions {
    fn default() -> Self {
        GpuFimOptions {
            fim: FimOptions::default(),
            max_batch: None,
            max_pairs: 1 << 27,
            submit_target_s: 0.1,
            kernel: GpuKernel::Auto,
            loop_budget: None,
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GpuStats {
    /// Batches run.
    pub batches: usize,
    /// Sources per batch (the largest).
    pub batch_size: usize,
    /// Iterations of the longest batch.
    pub iterations: u32,
    /// Tile solves (one vertex for up to 8 sources), all batches.
    pub updates: u64,
}

/// The kernel of an engine, with its pipelines and buffers.
enum Kernel {
    Jacobi(Jacobi),
    Lanes(Lanes),
    Sweep(Box<Sweep>),
}

/// A submitted chunk of iterations: where its control words land and its submission.
struct Chunk {
    readback: usize,
    index: wgpu::SubmissionIndex,
    mapped: Arc<AtomicBool>,
}

/// A converged batch's rows on their way to the host.
struct Rows {
    positions: Vec<usize>,
    slot: usize,
    bytes: u64,
    index: wgpu::SubmissionIndex,
    mapped: Arc<AtomicBool>,
}

/// Requests a read mapping of `range` of `buf` (after the submit that fills it); the flag is set
/// once the mapping succeeded, which a wait on that submission brings about.
fn map_flag(buf: &wgpu::Buffer, range: impl std::ops::RangeBounds<u64>) -> Arc<AtomicBool> {
    let ok = Arc::new(AtomicBool::new(false));
    let flag = ok.clone();
    buf.map_async(wgpu::MapMode::Read, range, move |r| {
        flag.store(r.is_ok(), Ordering::Release)
    });
    ok
}

/// The GPU FIM engine for one mesh.
pub struct GpuFim {
    ctx: GpuContext,
    n: usize,
    /// Each vertex's rank in the CPU engine's locality order, to group nearby sources.
    rank: Vec<u32>,
    /// The stencil graph, to group nearby sources ([`StencilGraph::group_order`]).
    graph: StencilGraph,
    options: GpuFimOptions,
    kernel: Kernel,
    dist: wgpu::Buffer,
    staging: [wgpu::Buffer; 2],
    ctrl: wgpu::Buffer,
    readback: [wgpu::Buffer; 2],
    /// Source groups of the batch running.
    groups: u32,
    batch: usize,
    iterations_per_submit: u32,
}

/// Sources per batch for `n` vertices on `ctx` under `options`: every per-pair buffer within one
/// storage binding and the largest buffer, all of them within the memory budget.
pub fn batch_size(ctx: &GpuContext, n: usize, options: &GpuFimOptions) -> Result<usize> {
    let kind = options.kernel.resolve(ctx, n)?;
    let per_pair = kind.device_bytes_per_pair();
    let n64 = n.max(1) as u64;
    let binding = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let by_binding = binding / (4 * n64);
    let by_budget = ctx.memory_budget / ((per_pair + STAGING_BYTES_PER_PAIR) * n64);
    let by_pairs = options.max_pairs / n64;
    let by_index = (u32::MAX as u64) / n64;
    let by_dispatch = (MAX_GROUPS_X as u64) * (WORKGROUP as u64);
    let s = by_binding
        .min(by_budget)
        .min(by_pairs)
        .min(by_index)
        .min(by_dispatch);
    if s < LANES as u64 {
        return Err(GpuError::TooLarge(format!(
            "one tile of {LANES} rows of {n} vertices needs {} bytes per buffer and {} bytes in all; the device allows {} per binding and the budget is {} (set ISOSCOPE_GPU_MEMORY_MIB to raise it)",
            4 * LANES as u64 * n64,
            (per_pair + STAGING_BYTES_PER_PAIR) * LANES as u64 * n64,
            binding,
            ctx.memory_budget
        )));
    }
    let s = options.max_batch.map_or(s, |m| (m as u64).min(s));
    let lanes = LANES as u64;
    // The sweep kernel's rows depend on which sources share a group (within the tolerance):
    // whole groups, whatever the batch, keep them independent of the batch size.
    let s = if kind == GpuKernel::Sweep {
        s.max(lanes)
    } else {
        s
    };
    // Whole tiles, unless fewer sources are asked for (the tile is then padded).
    Ok(if s >= lanes {
        s / lanes * lanes
    } else {
        s.max(1)
    } as usize)
}

impl GpuFim {
    /// Builds the engine for `mesh` on `ctx`: the CPU engine's stencils uploaded, the pipelines
    /// compiled, the batch buffers allocated (an out-of-memory here is an error, not a crash).
    pub fn for_mesh(
        ctx: GpuContext,
        mesh: &TriMesh,
        topo: &Topology,
        options: GpuFimOptions,
    ) -> Result<Self> {
        Self::new(ctx, &FimSolver::new(mesh, topo, options.fim), options)
    }

    /// Builds the engine for the problem of a CPU solver (its `options.fim` are not used).
    pub fn new(ctx: GpuContext, solver: &FimSolver, options: GpuFimOptions) -> Result<Self> {
        let tables = solver.tables();
        let n = tables.tolerance.len();
        let all: Vec<u32> = (0..n as u32).collect();
        let mut rank = vec![0u32; n];
        for (r, i) in solver.locality_order(&all).into_iter().enumerate() {
            rank[i] = r as u32;
        }
        Self::build(ctx, solver, &tables, rank, options)
    }

    fn build(
        ctx: GpuContext,
        solver: &FimSolver,
        tables: &StencilTables,
        rank: Vec<u32>,
        options: GpuFimOptions,
    ) -> Result<Self> {
        let n = tables.tolerance.len();
        let kind = options.kernel.resolve(&ctx, n)?;
        let batch = batch_size(&ctx, n, &options)?;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);

        use wgpu::BufferUsages as U;
        let lanes_total = (batch.div_ceil(LANES) * LANES) as u64;
        let pairs = lanes_total * n as u64;
        // The sweep kernel keeps its distances in a texture of its own.
        let dist_bytes = if kind == GpuKernel::Sweep {
            16
        } else {
            4 * pairs
        };
        let dist = buffer(device, "distances", dist_bytes, U::STORAGE | U::COPY_SRC);
        let ctrl = buffer(
            device,
            "control",
            4 * CTRL_WORDS as u64,
            U::STORAGE | U::COPY_SRC | U::COPY_DST,
        );
        let staging = [0, 1].map(|i| {
            buffer(
                device,
                &format!("staging {i}"),
                4 * pairs,
                U::MAP_READ | U::COPY_DST,
            )
        });
        let readback = [0, 1].map(|i| {
            buffer(
                device,
                &format!("readback {i}"),
                4 * CTRL_WORDS as u64,
                U::MAP_READ | U::COPY_DST,
            )
        });
        let kernel = match kind {
            GpuKernel::Lanes => Kernel::Lanes(Lanes::new(
                device,
                tables,
                lanes_total,
                &dist,
                &ctrl,
                options.loop_budget,
            )),
            GpuKernel::Sweep => Kernel::Sweep(Box::new(Sweep::new(
                device,
                &ctx.queue,
                &ctx.limits,
                solver,
                tables,
                lanes_total,
                &ctrl,
                options.loop_budget,
            )?)),
            _ => Kernel::Jacobi(Jacobi::new(device, tables, lanes_total, &dist, &ctrl)),
        };
        if let Some(e) = pollster::block_on(validation.pop()) {
            return Err(GpuError::Wgpu(e.to_string()));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::OutOfMemory(format!(
                "{e} (batch of {batch} sources × {n} vertices, {} MiB on the device)",
                (pairs * kind.device_bytes_per_pair()) >> 20
            )));
        }
        tracing::debug!(vertices = n, batch, kernel = kind.name(), "GPU FIM ready");
        Ok(GpuFim {
            ctx,
            n,
            options,
            rank,
            graph: StencilGraph::new(tables),
            kernel,
            dist,
            staging,
            ctrl,
            readback,
            groups: 0,
            batch,
            iterations_per_submit: 4,
        })
    }

    /// The kernel that iterates.
    pub fn kernel(&self) -> GpuKernel {
        match self.kernel {
            Kernel::Jacobi(_) => GpuKernel::Jacobi,
            Kernel::Lanes(_) => GpuKernel::Lanes,
            Kernel::Sweep(_) => GpuKernel::Sweep,
        }
    }

    /// Sources per batch.
    pub fn batch_size(&self) -> usize {
        self.batch
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.n
    }

    /// The device this engine runs on.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    fn check(&self) -> Result<()> {
        match self.ctx.take_failure() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn wait(&self, index: Option<wgpu::SubmissionIndex>) -> Result<()> {
        self.ctx
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: index,
                timeout: None,
            })
            .map_err(|e| match self.ctx.take_failure() {
                Some(f) => f,
                None => GpuError::DeviceLost(e.to_string()),
            })?;
        self.check()
    }

    /// Records `count` iterations of the running batch and a copy of the control words to
    /// `readback`.
    fn encode_iterations(&self, enc: &mut wgpu::CommandEncoder, count: u32, readback: usize) {
        match &self.kernel {
            Kernel::Jacobi(k) => k.encode_iterations(enc, count),
            Kernel::Lanes(k) => k.kernel.encode_iterations(enc, self.groups, count),
            Kernel::Sweep(k) => k.kernel.encode_iterations(enc, self.groups, count),
        }
        enc.copy_buffer_to_buffer(
            &self.ctrl,
            0,
            &self.readback[readback],
            0,
            4 * CTRL_WORDS as u64,
        );
    }

    /// Waits for a chunk's submission and returns the control words it read back (the buffer's
    /// map was requested right after the submit).
    fn read_ctrl(&self, chunk: Chunk) -> Result<[u32; CTRL_WORDS]> {
        self.wait(Some(chunk.index))?;
        if !chunk.mapped.load(Ordering::Acquire) {
            return Err(GpuError::Wgpu("could not map the control words".into()));
        }
        let buf = &self.readback[chunk.readback];
        let words = {
            let view = buf
                .get_mapped_range(..)
                .map_err(|e| GpuError::Wgpu(e.to_string()))?;
            let w: &[u32] = bytemuck::cast_slice(&view);
            std::array::from_fn(|i| w[i])
        };
        buf.unmap();
        Ok(words)
    }

    /// Records and submits one chunk of iterations whose control words land in `readback`.
    fn submit_chunk(&self, readback: usize) -> Chunk {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("fim chunk"),
            });
        self.encode_iterations(&mut enc, self.iterations_per_submit, readback);
        let index = self.ctx.queue.submit([enc.finish()]);
        let mapped = map_flag(&self.readback[readback], ..);
        Chunk {
            readback,
            index,
            mapped,
        }
    }

    /// Starts a batch: uploads its sources (padded to whole tiles with unused lanes), submits its
    /// start and two chunks of iterations.
    fn start_batch(&mut self, batch: &[u32]) -> VecDeque<Chunk> {
        let groups = batch.len().div_ceil(LANES);
        let mut lanes = batch.to_vec();
        lanes.resize(groups * LANES, u32::MAX);
        self.groups = groups as u32;
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("fim start"),
            });
        match &self.kernel {
            Kernel::Jacobi(k) => k.start(&self.ctx.queue, &mut enc, &lanes, self.n),
            Kernel::Lanes(k) => k.start(&self.ctx.queue, &mut enc, &lanes, self.n),
            Kernel::Sweep(k) => k.start(&self.ctx.queue, &mut enc, &lanes),
        }
        self.ctx.queue.submit([enc.finish()]);
        (0..2).map(|rb| self.submit_chunk(rb)).collect()
    }

    /// Runs a started batch to convergence, always one chunk queued behind the one whose control
    /// words are read. Returns (iterations, pair updates).
    fn converge(&mut self, mut in_flight: VecDeque<Chunk>) -> Result<(u32, u64)> {
        loop {
            let chunk = in_flight.pop_front().expect("a chunk in flight");
            let readback = chunk.readback;
            let started = Instant::now();
            let words = self.read_ctrl(chunk)?;
            let waited = started.elapsed().as_secs_f64();
            let done = match self.kernel {
                Kernel::Jacobi(_) => Jacobi::converged(&words),
                Kernel::Lanes(ref k) => k.kernel.converged(&words)?,
                Kernel::Sweep(ref k) => k.kernel.converged(&words)?,
            };
            if let Some(result) = done {
                // The chunk queued behind runs as empty dispatches; collect it so its readback
                // buffer is free again.
                for rest in in_flight.drain(..) {
                    self.read_ctrl(rest)?;
                }
                return Ok(result);
            }
            // Keep a submission near the target time: the wait covered about one chunk of work.
            let target = self.options.submit_target_s;
            if waited < target / 4.0 && self.iterations_per_submit < 256 {
                self.iterations_per_submit *= 2;
            } else if waited > target * 2.0 && self.iterations_per_submit > 2 {
                self.iterations_per_submit /= 2;
            }
            in_flight.push_back(self.submit_chunk(readback));
        }
    }

    /// Distances from every source in `sources`, handed to `sink` a batch at a time as (the
    /// positions in `sources` of the batch's rows, the rows: `positions.len() × n`, row-major).
    /// Sources are batched by locality, not in the order given. Unreached pairs (another
    /// component) are `f32::INFINITY`, as in the CPU engine.
    pub fn solve_rows_with(
        &mut self,
        sources: &[u32],
        mut sink: impl FnMut(&[usize], &[f32]) -> Result<()>,
    ) -> Result<GpuStats> {
        let n = self.n;
        if let Some(&bad) = sources.iter().find(|&&s| s as usize >= n) {
            return Err(GpuError::TooLarge(format!(
                "source {bad} is not a vertex (the mesh has {n})"
            )));
        }
        let mut stats = GpuStats {
            batch_size: self.batch.min(sources.len()),
            ..Default::default()
        };
        let order = self.graph.group_order(sources, &self.rank);
        // The batch whose rows wait in a staging buffer.
        let mut waiting: Option<Rows> = None;
        let mut rows = Vec::new();
        for (b, positions) in order.chunks(self.batch.max(1)).enumerate() {
            let batch: Vec<u32> = positions.iter().map(|&i| sources[i]).collect();
            let in_flight = self.start_batch(&batch);
            // While this batch runs, hand over the previous one's rows.
            if let Some(w) = waiting.take() {
                self.deliver(w, &mut rows, &mut sink)?;
            }
            let (iters, updates) = self.converge(in_flight)?;
            stats.iterations = stats.iterations.max(iters);
            stats.updates += updates;
            stats.batches += 1;
            let slot = b % 2;
            let bytes = 4 * (batch.len().div_ceil(LANES) * LANES * n) as u64;
            let mut enc = self
                .ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("fim rows"),
                });
            match &self.kernel {
                Kernel::Sweep(k) => k.copy_out(&mut enc, &self.staging[slot], bytes / 4),
                _ => enc.copy_buffer_to_buffer(&self.dist, 0, &self.staging[slot], 0, bytes),
            }
            let index = self.ctx.queue.submit([enc.finish()]);
            let mapped = map_flag(&self.staging[slot], ..bytes);
            waiting = Some(Rows {
                positions: positions.to_vec(),
                slot,
                bytes,
                index,
                mapped,
            });
        }
        if let Some(w) = waiting.take() {
            self.deliver(w, &mut rows, &mut sink)?;
        }
        Ok(stats)
    }

    /// Waits for a batch's tiles in staging, turns them into rows and hands them to `sink`.
    fn deliver(
        &self,
        Rows {
            positions,
            slot,
            bytes,
            index,
            mapped,
        }: Rows,
        rows: &mut Vec<f32>,
        sink: &mut impl FnMut(&[usize], &[f32]) -> Result<()>,
    ) -> Result<()> {
        self.wait(Some(index))?;
        if !mapped.load(Ordering::Acquire) {
            return Err(GpuError::Wgpu("could not map the distance rows".into()));
        }
        let n = self.n;
        let buf = &self.staging[slot];
        {
            let view = buf
                .get_mapped_range(..bytes)
                .map_err(|e| GpuError::Wgpu(e.to_string()))?;
            let tiles: &[f32] = bytemuck::cast_slice(&view);
            rows.clear();
            rows.resize(positions.len() * n, 0.0);
            for (r, row) in rows.chunks_exact_mut(n).enumerate() {
                let (g, lane) = (r / LANES, r % LANES);
                let group = &tiles[g * n * LANES..(g + 1) * n * LANES];
                for (v, d) in row.iter_mut().enumerate() {
                    let x = group[v * LANES + lane];
                    *d = if x >= UNREACHED { f32::INFINITY } else { x };
                }
            }
        }
        buf.unmap();
        sink(&positions, rows)
    }

    /// Distances from every source (`sources.len() × n`, row-major, in the order given).
    pub fn solve_rows(&mut self, sources: &[u32]) -> Result<(Vec<f32>, GpuStats)> {
        let n = self.n;
        let mut out = vec![0.0f32; sources.len() * n];
        let stats = self.solve_rows_with(sources, |positions, rows| {
            for (&p, row) in positions.iter().zip(rows.chunks_exact(n)) {
                out[p * n..(p + 1) * n].copy_from_slice(row);
            }
            Ok(())
        })?;
        Ok((out, stats))
    }
}
