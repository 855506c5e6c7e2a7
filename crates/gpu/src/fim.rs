//! Batched multi-source FIM on the GPU (`shaders/fim.wgsl`), rows streamed to the host.
//!
//! # Scheme
//! A batch is S sources × n vertices, one f32 distance per (source, vertex) pair, solved on the
//! same stencils (obtuse corners unfolded), local solver and per-vertex tolerance as the CPU
//! engine ([`isoscope_geodesic::FimSolver::tables`]). The active set is a list of pairs. One
//! iteration is three dispatches:
//!
//! 1. `solve` re-solves every active pair from all its stencils, reading the distances as they
//!    were when the iteration began, into a side array — a **Jacobi** step;
//! 2. `commit` stores each value that fell and, where it fell by more than the tolerance, queues
//!    the pairs whose stencils read it for the next iteration (each pair once per iteration: an
//!    `atomicMax` on a per-pair iteration stamp);
//! 3. `advance` turns the queued list into the current one and writes the indirect-dispatch
//!    arguments for it, so the host never reads the list length to launch the next iteration.
//!
//! Why Jacobi rather than `atomicMin` in place (Gauss–Seidel): the values a pair reads never
//! depend on the order in which the GPU schedules invocations, so the result is bit-for-bit the
//! same for every batch size, every binding split and every run, like the CPU engine's. The
//! cost is more iterations than an in-place sweep, each of them cheap (a few hundred per batch on
//! a 5k mesh), while an in-place scheme would also need atomics on every distance read-modify-write.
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
//! Memory: 20 bytes per pair on the device (distance, stamp, pending value, two lists) plus 8 of
//! host-visible staging; batches are sized so that every buffer fits one storage binding
//! (`max_storage_buffer_binding_size`: 128 MiB on lavapipe) and the device budget.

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

/// Device bytes per (source, vertex) pair of a batch: distance, stamp, pending, two lists.
pub const DEVICE_BYTES_PER_PAIR: u64 = 20;
/// Host-visible staging bytes per pair (two batches of rows).
pub const STAGING_BYTES_PER_PAIR: u64 = 8;

const WORKGROUP: u32 = 64;
const MAX_GROUPS_X: u32 = 65535;
/// Control words read back: see `CTRL_*` in the shader.
const CTRL_WORDS: usize = 8;
const CTRL_CURRENT: usize = 3;
const CTRL_ITER: usize = 2;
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
    /// (source, vertex) pair re-solves, all batches.
    pub updates: u64,
}

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    sources: u32,
    total: u32,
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
    stamp: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    args: wgpu::Buffer,
    staging: [wgpu::Buffer; 2],
    readback: [wgpu::Buffer; 2],
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
    /// Parity bind groups: [0] reads list 0 and fills list 1, [1] the reverse.
    group2: [wgpu::BindGroup; 2],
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
    first: usize,
    count: usize,
    slot: usize,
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
    if s == 0 {
        return Err(GpuError::TooLarge(format!(
            "one row of {n} vertices needs {} bytes per buffer and {} bytes in all; the device allows {} per binding and the budget is {} (set ISOSCOPE_GPU_MEMORY_MIB to raise it)",
            4 * n64,
            (DEVICE_BYTES_PER_PAIR + STAGING_BYTES_PER_PAIR) * n64,
            binding,
            ctx.memory_budget
        )));
    }
    Ok(options.max_batch.map_or(s, |m| (m as u64).min(s)).max(1) as usize)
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
    pub fn new(
        ctx: GpuContext,
        mesh: &TriMesh,
        topo: &Topology,
        options: GpuFimOptions,
    ) -> Result<Self> {
        let solver = FimSolver::new(mesh, topo, options.fim);
        Self::from_tables(ctx, &solver.tables(), options)
    }

    /// Builds the engine from a CPU solver's tables.
    pub fn from_tables(
        ctx: GpuContext,
        tables: &StencilTables,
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
            entries: &[
                storage_entry(0, false),
                storage_entry(1, false),
                storage_entry(2, false),
                storage_entry(3, false),
            ],
        });
        let bgl3 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim dispatch args"),
            entries: &[storage_entry(0, false)],
        });
        let bgl2 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim lists"),
            entries: &[
                storage_entry(0, true),
                storage_entry(1, false),
                uniform_entry(2),
            ],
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
        let pairs = (batch * n) as u64;
        let params = buffer(device, "params", 16, U::UNIFORM | U::COPY_DST);
        let sources = buffer(
            device,
            "batch sources",
            4 * batch as u64,
            U::STORAGE | U::COPY_DST,
        );
        let offsets = upload(device, "stencil offsets", &tables.stencil_offsets);
        let inputs = upload(device, "stencil inputs", &tables.stencil_inputs);
        let frames = upload(device, "stencil frames", &tables.stencil_frames);
        let dep_offsets = upload(device, "dependent offsets", &tables.dependent_offsets);
        let deps = upload(device, "dependents", &tables.dependents);
        let tolerance = upload(device, "tolerance", &tables.tolerance);
        let dist = buffer(device, "distances", 4 * pairs, U::STORAGE | U::COPY_SRC);
        let stamp = buffer(device, "stamps", 4 * pairs, U::STORAGE | U::COPY_DST);
        let pending = buffer(device, "pending", 4 * pairs, U::STORAGE);
        let list0 = buffer(device, "list 0", 4 * pairs, U::STORAGE);
        let list1 = buffer(device, "list 1", 4 * pairs, U::STORAGE);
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
                label: Some("parity"),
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
            &[&dist, &stamp, &pending, &ctrl],
        );
        let group3 = bind_group(device, &bgl3, "fim dispatch args", &[&args]);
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
            state: BatchState {
                params,
                sources,
                dist,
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

    /// Records batch initialisation: control words, distances, stamps, seeds, first list.
    fn encode_start(&self, enc: &mut wgpu::CommandEncoder, sources: usize) {
        let st = &self.state;
        let total = (sources * self.n) as u64;
        enc.clear_buffer(&st.stamp, 0, Some(4 * total.max(1)));
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim start"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &st.group0, &[]);
        pass.set_bind_group(1, &st.group1, &[]);
        pass.set_bind_group(2, &st.group2[1], &[]);
        pass.set_pipeline(&self.pipelines.begin);
        pass.dispatch_workgroups(1, 1, 1);
        let (gx, gy) = Self::groups_2d((total as u32).div_ceil(WORKGROUP));
        pass.set_pipeline(&self.pipelines.fill);
        pass.dispatch_workgroups(gx, gy, 1);
        pass.set_pipeline(&self.pipelines.seed);
        pass.dispatch_workgroups((sources as u32).div_ceil(WORKGROUP), 1, 1);
        pass.set_pipeline(&self.pipelines.advance);
        pass.set_bind_group(3, &st.group3, &[]);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Records `count` iterations (starting with parity 0, as every chunk does: a chunk has an
    /// even number of iterations) and a copy of the control words to `readback`.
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

    /// Starts a batch: uploads its sources, submits its start and two chunks of iterations.
    fn start_batch(&self, batch: &[u32]) -> VecDeque<Chunk> {
        let st = &self.state;
        let params = Params {
            n: self.n as u32,
            sources: batch.len() as u32,
            total: (batch.len() * self.n) as u32,
            _pad: 0,
        };
        self.ctx
            .queue
            .write_buffer(&st.params, 0, bytemuck::bytes_of(&params));
        self.ctx
            .queue
            .write_buffer(&st.sources, 0, bytemuck::cast_slice(batch));
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("fim start"),
            });
        self.encode_start(&mut enc, batch.len());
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

    /// Distances from every source in `sources`, in order, handed to `sink` a batch at a time as
    /// (index of the batch's first source, its rows: `batch × n`, row-major). Unreached pairs
    /// (another component) are `f32::INFINITY`, as in the CPU engine.
    pub fn solve_rows_with(
        &mut self,
        sources: &[u32],
        mut sink: impl FnMut(usize, &[f32]) -> Result<()>,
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
        let batches: Vec<&[u32]> = sources.chunks(self.batch.max(1)).collect();
        // The batch whose rows wait in a staging buffer.
        let mut waiting: Option<Rows> = None;
        let mut row = Vec::new();
        let mut first = 0usize;
        for (b, batch) in batches.iter().enumerate() {
            let in_flight = self.start_batch(batch);
            // While this batch runs, hand over the previous one's rows.
            if let Some(w) = waiting.take() {
                self.deliver(w, &mut row, &mut sink)?;
            }
            let (iters, updates) = self.converge(in_flight)?;
            stats.iterations = stats.iterations.max(iters);
            stats.updates += updates;
            stats.batches += 1;
            let slot = b % 2;
            let bytes = 4 * (batch.len() * n) as u64;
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
                first,
                count: batch.len(),
                slot,
                index,
                mapped,
            });
            first += batch.len();
        }
        if let Some(w) = waiting.take() {
            self.deliver(w, &mut row, &mut sink)?;
        }
        Ok(stats)
    }

    /// Waits for a batch's rows in staging and hands them to `sink`.
    fn deliver(
        &self,
        Rows {
            first,
            count,
            slot,
            index,
            mapped,
        }: Rows,
        row: &mut Vec<f32>,
        sink: &mut impl FnMut(usize, &[f32]) -> Result<()>,
    ) -> Result<()> {
        self.wait(Some(index))?;
        if !mapped.load(Ordering::Acquire) {
            return Err(GpuError::Wgpu("could not map the distance rows".into()));
        }
        let buf = &self.state.staging[slot];
        let bytes = 4 * (count * self.n) as u64;
        {
            let view = buf
                .get_mapped_range(..bytes)
                .map_err(|e| GpuError::Wgpu(e.to_string()))?;
            let d: &[f32] = bytemuck::cast_slice(&view);
            row.clear();
            row.extend(
                d.iter()
                    .map(|&x| if x >= UNREACHED { f32::INFINITY } else { x }),
            );
        }
        buf.unmap();
        sink(first, row)
    }

    /// Distances from every source (`sources.len() × n`, row-major).
    pub fn solve_rows(&mut self, sources: &[u32]) -> Result<(Vec<f32>, GpuStats)> {
        let n = self.n;
        let mut out = vec![0.0f32; sources.len() * n];
        let stats = self.solve_rows_with(sources, |first, rows| {
            out[first * n..first * n + rows.len()].copy_from_slice(rows);
            Ok(())
        })?;
        Ok((out, stats))
    }
}
