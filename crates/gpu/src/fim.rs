//! Batched multi-source FIM on the GPU (`shaders/fim.wgsl`), rows streamed to the host.
//!
//! # Scheme
//! The CPU engine's discrete problem ([`isoscope_geodesic::FimSolver::tables`]: the same stencils
//! with obtuse corners unfolded, the same local solver, the same per-vertex tolerance), solved
//! for a batch of sources at once. Sources are sorted so that nearby ones come together and cut
//! into groups of [`LANES`]; a *tile* is (group, vertex) and holds that vertex's 8 distances side
//! by side, so 8 consecutive invocations share one vertex, its stencils and 32 contiguous bytes
//! — the GPU form of the CPU engine's struct-of-arrays lanes (coalesced on a GPU, one 256-bit
//! vector on lavapipe). The active set is a list of tiles with a mask of active lanes. One
//! iteration is three dispatches:
//!
//! 1. `solve` re-solves every active (tile, lane) from all the vertex's stencils, reading the
//!    distances as they were when the iteration began, into a side array — a **Jacobi** step;
//! 2. `commit` stores each value that fell and, where it fell by more than the tolerance,
//!    activates the same lane of the tiles whose stencils read the vertex (mask bit by
//!    `atomicOr`; the tile listed once per iteration by an `atomicMax` on its stamp);
//! 3. `advance` turns the filled list into the current one and writes the indirect-dispatch
//!    arguments for it, so the host never reads a list length to launch the next iteration.
//!
//! Why Jacobi rather than an in-place `atomicMin` on the distances (Gauss–Seidel): a lane's values
//! then depend only on its own source, never on how the GPU schedules invocations or on the
//! other lanes, so the result is bit-for-bit the same for every batch size, grouping and run, like
//! the CPU engine's; the in-place scheme converges in fewer iterations but not reproducibly.
//! Measured on lavapipe (5k creature, all pairs), the layouts tried: one (source, vertex) pair
//! per invocation in random order, pulling, 67 s; the same pushing from changed pairs with
//! `atomicMin` candidates, 108 s (more atomics, no fewer stencils); tiles of 8 lanes, see the
//! README.
//!
//! Convergence is read back every few iterations only: the host submits chunks of iterations,
//! keeps the next chunk queued while it reads the current list length of the previous one (a
//! converged batch runs its queued chunk as empty dispatches), and adapts the chunk length so a
//! submission stays far below a desktop watchdog (about 2 s).
//!
//! Streaming: when a batch has converged its distances are copied into one of two host-visible
//! staging buffers, and the next batch starts on the GPU before the host maps the staging buffer
//! and hands the rows to the caller. Host memory is two batches of rows.
//!
//! Memory: 10 bytes per pair on the device (distance and pending value; mask, stamp and two list
//! entries per tile of 8) plus 8 of host-visible staging; batches are sized so that every buffer
//! fits one storage binding (`max_storage_buffer_binding_size`: 128 MiB on lavapipe) and the
//! device budget.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use isoscope_geodesic::{FimOptions, FimSolver, StencilTables, local_solver::UNREACHED};
use isoscope_mesh::{Topology, TriMesh};

use crate::device::GpuContext;
use crate::error::{GpuError, Result};

/// The WGSL source of the FIM kernels.
pub const FIM_WGSL: &str = include_str!("../../../shaders/fim.wgsl");

/// Device bytes per (source, vertex) pair of a batch: distance, pending value, and a lane's share
/// of its tile's mask, stamp and two list entries.
pub const DEVICE_BYTES_PER_PAIR: u64 = 10;
/// Sources per tile: the lanes that share a vertex.
pub const LANES: usize = 8;
/// Host-visible staging bytes per pair (two batches of rows).
pub const STAGING_BYTES_PER_PAIR: u64 = 8;

const WORKGROUP: u32 = 64;
const MAX_GROUPS_X: u32 = 65535;
/// Control words read back: see `CTRL_*` in the shader.
const CTRL_WORDS: usize = 8;
const CTRL_ITER: usize = 2;
const CTRL_CURRENT: usize = 3;
const CTRL_UPDATES_LO: usize = 4;
const CTRL_UPDATES_HI: usize = 5;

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
}

impl Default for GpuFimOptions {
    fn default() -> Self {
        GpuFimOptions {
            fim: FimOptions::default(),
            max_batch: None,
            max_pairs: 1 << 27,
            submit_target_s: 0.1,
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

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    groups: u32,
    tiles: u32,
    _pad: u32,
}

struct Pipelines {
    begin: wgpu::ComputePipeline,
    fill: wgpu::ComputePipeline,
    seed: wgpu::ComputePipeline,
    solve: wgpu::ComputePipeline,
    commit: wgpu::ComputePipeline,
    advance: wgpu::ComputePipeline,
}

/// Per-batch device state, allocated once for the largest batch.
struct BatchState {
    params: wgpu::Buffer,
    sources: wgpu::Buffer,
    dist: wgpu::Buffer,
    mask: wgpu::Buffer,
    stamp: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    args: wgpu::Buffer,
    staging: [wgpu::Buffer; 2],
    readback: [wgpu::Buffer; 2],
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
    /// Parity bind groups: [0] reads list 0 and fills list 1, [1] the reverse.
    group2: [wgpu::BindGroup; 2],
    /// The indirect arguments, bound only for `advance`.
    group3: wgpu::BindGroup,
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
    options: GpuFimOptions,
    pipelines: Pipelines,
    state: BatchState,
    batch: usize,
    iterations_per_submit: u32,
}

/// Sources per batch for `n` vertices on `ctx` under `options`: every per-pair buffer within one
/// storage binding and the largest buffer, all of them within the memory budget.
pub fn batch_size(ctx: &GpuContext, n: usize, options: &GpuFimOptions) -> Result<usize> {
    let n64 = n.max(1) as u64;
    let binding = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let by_binding = binding / (4 * n64);
    let by_budget = ctx.memory_budget / ((DEVICE_BYTES_PER_PAIR + STAGING_BYTES_PER_PAIR) * n64);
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
            (DEVICE_BYTES_PER_PAIR + STAGING_BYTES_PER_PAIR) * LANES as u64 * n64,
            binding,
            ctx.memory_budget
        )));
    }
    let s = options.max_batch.map_or(s, |m| (m as u64).min(s));
    // Whole tiles, unless fewer sources are asked for (the tile is then padded).
    let lanes = LANES as u64;
    Ok(if s >= lanes {
        s / lanes * lanes
    } else {
        s.max(1)
    } as usize)
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    label: &str,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &entries,
    })
}

/// A storage buffer holding `data` (at least 4 bytes, so empty tables still bind).
fn upload<T: bytemuck::Pod>(device: &wgpu::Device, label: &str, data: &[T]) -> wgpu::Buffer {
    use wgpu::util::DeviceExt;
    let mut bytes = bytemuck::cast_slice::<T, u8>(data).to_vec();
    while bytes.len() < 16 || !bytes.len().is_multiple_of(4) {
        bytes.push(0);
    }
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &bytes,
        usage: wgpu::BufferUsages::STORAGE,
    })
}

fn buffer(
    device: &wgpu::Device,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16).next_multiple_of(4),
        usage,
        mapped_at_creation: false,
    })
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
        Self::build(ctx, &tables, rank, options)
    }

    fn build(
        ctx: GpuContext,
        tables: &StencilTables,
        rank: Vec<u32>,
        options: GpuFimOptions,
    ) -> Result<Self> {
        let n = tables.tolerance.len();
        let batch = batch_size(&ctx, n, &options)?;
        let device = &ctx.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);

        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fim.wgsl"),
            source: wgpu::ShaderSource::Wgsl(FIM_WGSL.into()),
        });
        let bgl0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim mesh"),
            entries: &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, true),
                storage_entry(5, true),
                storage_entry(6, true),
                storage_entry(7, true),
            ],
        });
        let bgl1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim batch"),
            entries: &(0..5).map(|i| storage_entry(i, false)).collect::<Vec<_>>(),
        });
        let bgl2 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim lists"),
            entries: &[
                storage_entry(0, true),
                storage_entry(1, false),
                uniform_entry(2),
            ],
        });
        let bgl3 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim dispatch args"),
            entries: &[storage_entry(0, false)],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fim"),
            bind_group_layouts: &[Some(&bgl0), Some(&bgl1), Some(&bgl2)],
            immediate_size: 0,
        });
        let layout_advance = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fim advance"),
            bind_group_layouts: &[Some(&bgl0), Some(&bgl1), Some(&bgl2), Some(&bgl3)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(if entry == "advance" {
                    &layout_advance
                } else {
                    &layout
                }),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipelines = Pipelines {
            begin: pipeline("begin"),
            fill: pipeline("fill"),
            seed: pipeline("seed"),
            solve: pipeline("solve"),
            commit: pipeline("commit"),
            advance: pipeline("advance"),
        };

        use wgpu::BufferUsages as U;
        let lanes_total = (batch.div_ceil(LANES) * LANES) as u64;
        let tiles = lanes_total / LANES as u64 * n as u64;
        let pairs = lanes_total * n as u64;
        let params = buffer(device, "params", 16, U::UNIFORM | U::COPY_DST);
        let sources = buffer(
            device,
            "batch sources",
            4 * lanes_total,
            U::STORAGE | U::COPY_DST,
        );
        let offsets = upload(device, "stencil offsets", &tables.stencil_offsets);
        let inputs = upload(device, "stencil inputs", &tables.stencil_inputs);
        let frames = upload(device, "stencil frames", &tables.stencil_frames);
        let dep_offsets = upload(device, "dependent offsets", &tables.dependent_offsets);
        let deps = upload(device, "dependents", &tables.dependents);
        let tolerance = upload(device, "tolerance", &tables.tolerance);
        let dist = buffer(device, "distances", 4 * pairs, U::STORAGE | U::COPY_SRC);
        let pending = buffer(device, "pending", 4 * pairs, U::STORAGE);
        let mask = buffer(device, "masks", 4 * tiles, U::STORAGE | U::COPY_DST);
        let stamp = buffer(device, "stamps", 4 * tiles, U::STORAGE | U::COPY_DST);
        let list0 = buffer(device, "list 0", 4 * tiles, U::STORAGE);
        let list1 = buffer(device, "list 1", 4 * tiles, U::STORAGE);
        let ctrl = buffer(
            device,
            "control",
            4 * CTRL_WORDS as u64,
            U::STORAGE | U::COPY_SRC,
        );
        let args = buffer(device, "dispatch args", 16, U::STORAGE | U::INDIRECT);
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
        let parity = [[0u32, 1, 0, 0], [1u32, 0, 0, 0]].map(|p| {
            use wgpu::util::DeviceExt;
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("list parity"),
                contents: bytemuck::cast_slice(&p),
                usage: U::UNIFORM,
            })
        });
        let group0 = bind_group(
            device,
            &bgl0,
            "fim mesh",
            &[
                &params,
                &offsets,
                &inputs,
                &frames,
                &dep_offsets,
                &deps,
                &tolerance,
                &sources,
            ],
        );
        let group1 = bind_group(
            device,
            &bgl1,
            "fim batch",
            &[&dist, &pending, &mask, &stamp, &ctrl],
        );
        let group2 = [
            bind_group(
                device,
                &bgl2,
                "fim lists 0→1",
                &[&list0, &list1, &parity[0]],
            ),
            bind_group(
                device,
                &bgl2,
                "fim lists 1→0",
                &[&list1, &list0, &parity[1]],
            ),
        ];
        let group3 = bind_group(device, &bgl3, "fim dispatch args", &[&args]);
        if let Some(e) = pollster::block_on(validation.pop()) {
            return Err(GpuError::Wgpu(e.to_string()));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(GpuError::OutOfMemory(format!(
                "{e} (batch of {batch} sources × {n} vertices, {} MiB on the device)",
                (pairs * DEVICE_BYTES_PER_PAIR) >> 20
            )));
        }
        tracing::debug!(vertices = n, batch, "GPU FIM ready");
        Ok(GpuFim {
            ctx,
            n,
            options,
            pipelines,
            rank,
            state: BatchState {
                params,
                sources,
                dist,
                mask,
                stamp,
                ctrl,
                args,
                staging,
                readback,
                group0,
                group1,
                group2,
                group3,
            },
            batch,
            iterations_per_submit: 4,
        })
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

    fn groups_2d(groups: u32) -> (u32, u32) {
        let gx = groups.clamp(1, MAX_GROUPS_X);
        (gx, groups.div_ceil(gx).max(1))
    }

    /// Records batch initialisation: control words, distances, masks, stamps, seeds, first list.
    fn encode_start(&self, enc: &mut wgpu::CommandEncoder, groups: usize) {
        let st = &self.state;
        let tiles = (groups * self.n) as u64;
        enc.clear_buffer(&st.stamp, 0, Some(4 * tiles.max(1)));
        enc.clear_buffer(&st.mask, 0, Some(4 * tiles.max(1)));
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim start"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &st.group0, &[]);
        pass.set_bind_group(1, &st.group1, &[]);
        pass.set_bind_group(2, &st.group2[1], &[]);
        pass.set_bind_group(3, &st.group3, &[]);
        pass.set_pipeline(&self.pipelines.begin);
        pass.dispatch_workgroups(1, 1, 1);
        let (gx, gy) = Self::groups_2d((tiles * LANES as u64).div_ceil(WORKGROUP as u64) as u32);
        pass.set_pipeline(&self.pipelines.fill);
        pass.dispatch_workgroups(gx, gy, 1);
        pass.set_pipeline(&self.pipelines.seed);
        pass.dispatch_workgroups(((groups * LANES) as u32).div_ceil(WORKGROUP), 1, 1);
        pass.set_pipeline(&self.pipelines.advance);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Records `count` iterations (an even number, starting from list 0 as every chunk does) and a
    /// copy of the control words to `readback`.
    fn encode_iterations(&self, enc: &mut wgpu::CommandEncoder, count: u32, readback: usize) {
        let st = &self.state;
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("fim iterations"),
                timestamp_writes: None,
            });
            pass.set_bind_group(0, &st.group0, &[]);
            pass.set_bind_group(1, &st.group1, &[]);
            for it in 0..count {
                pass.set_bind_group(2, &st.group2[(it % 2) as usize], &[]);
                pass.set_pipeline(&self.pipelines.solve);
                pass.dispatch_workgroups_indirect(&st.args, 0);
                pass.set_pipeline(&self.pipelines.commit);
                pass.dispatch_workgroups_indirect(&st.args, 0);
                pass.set_pipeline(&self.pipelines.advance);
                pass.set_bind_group(3, &st.group3, &[]);
                pass.dispatch_workgroups(1, 1, 1);
            }
        }
        enc.copy_buffer_to_buffer(
            &st.ctrl,
            0,
            &st.readback[readback],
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
        let buf = &self.state.readback[chunk.readback];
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
        let mapped = map_flag(&self.state.readback[readback], ..);
        Chunk {
            readback,
            index,
            mapped,
        }
    }

    /// Starts a batch: uploads its sources (padded to whole tiles with unused lanes), submits its
    /// start and two chunks of iterations.
    fn start_batch(&self, batch: &[u32]) -> VecDeque<Chunk> {
        let st = &self.state;
        let groups = batch.len().div_ceil(LANES);
        let mut lanes = batch.to_vec();
        lanes.resize(groups * LANES, u32::MAX);
        let params = Params {
            n: self.n as u32,
            groups: groups as u32,
            tiles: (groups * self.n) as u32,
            _pad: 0,
        };
        self.ctx
            .queue
            .write_buffer(&st.params, 0, bytemuck::bytes_of(&params));
        self.ctx
            .queue
            .write_buffer(&st.sources, 0, bytemuck::cast_slice(&lanes));
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("fim start"),
            });
        self.encode_start(&mut enc, groups);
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
            // Converged when the list for the next iteration is empty.
            if words[CTRL_CURRENT] == 0 {
                // The chunk queued behind runs as empty dispatches; collect it so its readback
                // buffer is free again.
                for rest in in_flight.drain(..) {
                    self.read_ctrl(rest)?;
                }
                let updates = words[CTRL_UPDATES_LO] as u64 | (words[CTRL_UPDATES_HI] as u64) << 32;
                return Ok((words[CTRL_ITER].saturating_sub(1), updates));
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
        let mut order: Vec<usize> = (0..sources.len()).collect();
        order.sort_by_key(|&i| (self.rank[sources[i] as usize], i));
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
            enc.copy_buffer_to_buffer(&self.state.dist, 0, &self.state.staging[slot], 0, bytes);
            let index = self.ctx.queue.submit([enc.finish()]);
            let mapped = map_flag(&self.state.staging[slot], ..bytes);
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
        let buf = &self.state.staging[slot];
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
