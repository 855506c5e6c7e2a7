//! The sweep kernel (`shaders/fim_sweep.wgsl`): one subgroup per group of [`LANES`] sources
//! re-solves every vertex in place, in a few fixed orderings of the mesh, until a sweep changes
//! nothing — ordered Gauss–Seidel sweeps (the fast sweeping method on triangle meshes, Qian,
//! Zhang & Zhao, SIAM J. Numer. Anal. 45(1), 2007) with the CPU engine's stencils and local
//! solver, and no active list.
//!
//! The orderings are intrinsic: the vertices by their geodesic distance from one of
//! [`DIRECTIONS`] reference vertices spread over the mesh by farthest-point sampling (the CPU
//! engine's single-source rows), each walked forwards and backwards. A front that runs along an
//! ordering crosses the whole mesh in one sweep; on the generated 5k creature a group of 8 nearby
//! sources converges in about 25 sweeps (a CPU model of the kernel, every pair compared with the
//! CPU engine, max difference 2e-6).
//!
//! Why on a software adapter: lavapipe runs a subgroup as one SIMD vector and runs the bookkeeping
//! of an active list (per-lane masked loads and stores of values every lane shares, both sides of
//! each branch) far slower than the solver's arithmetic — doubling the lanes kernel's stencil
//! solves cost 5 %, doubling its activation step 56 %. Here every lane runs the same loop over the
//! same stencils and nothing is shared but the stop: more solves, almost no bookkeeping.
//!
//! A group pauses at a vertex boundary once it has spent its budget of loop trips (one per
//! stencil) and the host re-dispatches until every group has converged: Mesa's llvmpipe silently
//! ends all loops of an invocation after [`crate::lanes::LOOP_TRIPS`] trips (see
//! [`crate::lanes`]). Should the limit still cut a dispatch short, the solve fails with an error
//! instead of returning wrong rows.

use isoscope_geodesic::local_solver::CornerGeometry;
use isoscope_geodesic::{FimSolver, StencilTables};

use crate::buffers::{
    bind_group, buffer, groups_2d, pipeline, storage_entry, uniform_entry, upload,
};
use crate::error::{GpuError, Result};
use crate::fim::{CTRL_WORDS, LANES};
use crate::lanes::LOOP_TRIPS;

/// The WGSL source of the sweep kernels.
pub const FIM_SWEEP_WGSL: &str = include_str!("../../../shaders/fim_sweep.wgsl");

/// Orderings of the vertices (each swept forwards and backwards).
pub const DIRECTIONS: usize = 4;

/// Device bytes per (source, vertex) pair besides the distance: none.
pub(crate) const EXTRA_BYTES_PER_PAIR: u64 = 0;

/// Storage buffers the kernel binds in one stage.
const STORAGE_BINDINGS: u32 = 6;

/// Bytes of one stencil record.
const RECORD_BYTES: u64 = 32;

const CTRL_RUNNING: usize = 0;
const CTRL_SWEEPS: usize = 1;
const CTRL_UPDATES_LO: usize = 2;
const CTRL_UPDATES_HI: usize = 3;
const CTRL_CUT: usize = 4;

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    groups: u32,
    records: u32,
    directions: u32,
    budget: u32,
    width_log2: u32,
    _pad: [u32; 2],
}

/// Why the sweep kernel cannot run on `ctx` for `stencils` stencils, if it cannot: subgroup
/// operations with subgroups of at least [`LANES`] invocations, enough storage bindings, and the
/// records of all orderings within one binding.
pub fn unsupported(ctx: &crate::GpuContext, stencils: u64) -> Option<String> {
    let name = &ctx.info.name;
    let records = stencils * DIRECTIONS as u64 * RECORD_BYTES;
    let binding = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    if !ctx.features.contains(wgpu::Features::SUBGROUP) {
        Some(format!("{name} has no subgroup operations"))
    } else if ctx.info.subgroup_min_size < LANES as u32 {
        Some(format!(
            "{name} has subgroups of {}, fewer than the {LANES} lanes of a group",
            ctx.info.subgroup_min_size
        ))
    } else if ctx.limits.max_storage_buffers_per_shader_stage < STORAGE_BINDINGS {
        Some(format!(
            "{name} allows {} storage buffers per shader stage, the kernel binds {STORAGE_BINDINGS}",
            ctx.limits.max_storage_buffers_per_shader_stage
        ))
    } else if records > binding {
        Some(format!(
            "the stencil records of {DIRECTIONS} orderings take {records} bytes, more than one binding of {name} ({binding})"
        ))
    } else {
        None
    }
}

/// The sweep orderings of `solver`'s mesh: for each of [`DIRECTIONS`] reference vertices (the
/// first the farthest from vertex 0, each next the farthest from those before), the vertices by
/// geodesic distance from it (unreached ones last), ties by index.
pub fn orderings(solver: &FimSolver) -> Vec<Vec<u32>> {
    let n = solver.vertex_count();
    if n == 0 {
        return vec![Vec::new(); DIRECTIONS];
    }
    let farthest = |d: &[f32]| -> u32 {
        (0..n)
            .filter(|&v| d[v].is_finite())
            .max_by(|&a, &b| d[a].total_cmp(&d[b]).then(b.cmp(&a)))
            .unwrap_or(0) as u32
    };
    let (first, _) = solver.solve_rows(&[0]);
    let mut nearest = vec![f32::INFINITY; n];
    let mut reference = farthest(&first);
    let mut orders = Vec::with_capacity(2 * DIRECTIONS);
    for _ in 0..DIRECTIONS {
        let (row, _) = solver.solve_rows(&[reference]);
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by(|&a, &b| row[a as usize].total_cmp(&row[b as usize]).then(a.cmp(&b)));
        let backwards = order.iter().rev().copied().collect();
        orders.push(order);
        orders.push(backwards);
        for (m, d) in nearest.iter_mut().zip(&row) {
            *m = m.min(*d);
        }
        reference = farthest(&nearest);
    }
    orders
}

/// A vertex's stencils as chains of the vertices they read: consecutive stencils of a chain
/// share a vertex (around a fan of triangles, (n0, n1), (n1, n2), …), so a sweep loads one
/// distance per stencil. Each chain is its first vertex, then per step the next vertex and the
/// frame (edge, along, height) of the stencil from the one before it, oriented so that x1 is the
/// one before.
fn chains(tables: &StencilTables, v: usize) -> Vec<(u32, Vec<(u32, [f32; 3])>)> {
    let range = tables.stencil_offsets[v] as usize..tables.stencil_offsets[v + 1] as usize;
    let mut unused: Vec<usize> = range.collect();
    let mut out = Vec::new();
    let degree = |unused: &[usize], x: u32| {
        unused
            .iter()
            .map(|&s| {
                let [a, b] = tables.stencil_inputs[s];
                (a == x) as usize + (b == x) as usize
            })
            .sum::<usize>()
    };
    while !unused.is_empty() {
        // Start where a chain must end (an odd number of stencils left), else anywhere.
        let ends: Vec<u32> = unused
            .iter()
            .flat_map(|&s| tables.stencil_inputs[s])
            .collect();
        let first = ends
            .iter()
            .copied()
            .find(|&x| degree(&unused, x) % 2 == 1)
            .unwrap_or(ends[0]);
        let mut at = first;
        let mut steps = Vec::new();
        while let Some(i) = unused.iter().position(|&s| tables.stencil_inputs[s].contains(&at)) {
            let s = unused.swap_remove(i);
            let [a, b] = tables.stencil_inputs[s];
            let [edge, along, height, _] = tables.stencil_frames[s];
            if a == at {
                steps.push((b, [edge, along, height]));
                at = b;
            } else {
                steps.push((a, [edge, edge - along, height]));
                at = a;
            }
        }
        out.push((first, steps));
    }
    out
}

/// Marks a record as a chain's start: its first word is the chain's first vertex with this bit,
/// the second the vertex updated, the third its tolerance.
const START: u32 = 1 << 31;

/// The stencil records of every ordering, in sweep order, 4 words each: per vertex, per chain
/// ([`chains`]) a start record, then per step the next vertex and the frame as f32 bits. Every
/// ordering has the same number of records.
pub fn sweep_records(tables: &StencilTables, orders: &[Vec<u32>]) -> Vec<[u32; 4]> {
    let n = tables.tolerance.len();
    let per_vertex: Vec<Vec<[u32; 4]>> = (0..n)
        .map(|v| {
            let mut recs = Vec::new();
            for (first, steps) in chains(tables, v) {
                recs.push([first | START, v as u32, tables.tolerance[v].to_bits(), 0]);
                for (x, [edge, along, height]) in steps {
                    recs.push([x, edge.to_bits(), along.to_bits(), height.to_bits()]);
                }
            }
            if recs.is_empty() {
                // A vertex no stencil updates (isolated): a head reading itself.
                recs.push([v as u32 | START, v as u32, 0, 0]);
            }
            let count = recs.len() as u32;
            recs[0][3] = count;
            recs
        })
        .collect();
    let mut out = Vec::new();
    for order in orders {
        for &v in order {
            out.extend_from_slice(&per_vertex[v as usize]);
        }
    }
    out
}

/// The sweep kernel's pipelines, buffers and bind groups, for the largest batch.
pub(crate) struct Sweep {
    fill: wgpu::ComputePipeline,
    seed: wgpu::ComputePipeline,
    run: wgpu::ComputePipeline,
    params: wgpu::Buffer,
    sources: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    records: u32,
    /// Loop trips of a group per dispatch.
    budget: u32,
    width_log2: u32,
    /// The distances, texel (g·n + v)·8 + lane in rows of 2^width_log2.
    dist: wgpu::Texture,
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
}

impl Sweep {
    /// Compiles the kernels and allocates the buffers for `lanes_total` sources, binding the
    /// driver's distance and control buffers.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        limits: &wgpu::Limits,
        solver: &FimSolver,
        tables: &StencilTables,
        lanes_total: u64,
        ctrl: &wgpu::Buffer,
        loop_budget: Option<u32>,
    ) -> Result<Self> {
        let n = tables.tolerance.len();

        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fim_sweep.wgsl"),
            source: wgpu::ShaderSource::Wgsl(FIM_SWEEP_WGSL.into()),
        });
        let bgl0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim sweep mesh"),
            entries: &[
                uniform_entry(0),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::ReadOnly,
                        format: wgpu::TextureFormat::Rgba32Uint,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                },
                storage_entry(2, true),
            ],
        });
        let bgl1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim sweep batch"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::StorageTexture {
                        access: wgpu::StorageTextureAccess::ReadWrite,
                        format: wgpu::TextureFormat::R32Float,
                        view_dimension: wgpu::TextureViewDimension::D2,
                    },
                    count: None,
                },
                storage_entry(1, false),
                storage_entry(2, false),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fim sweep"),
            bind_group_layouts: &[Some(&bgl0), Some(&bgl1)],
            immediate_size: 0,
        });
        use wgpu::BufferUsages as U;
        let groups = lanes_total / LANES as u64;
        // A group pauses at the first vertex boundary after its budget: at most a vertex's
        // stencils and the end of a sweep beyond it.
        let step = (0..n)
            .map(|v| tables.stencil_offsets[v + 1] - tables.stencil_offsets[v])
            .max()
            .unwrap_or(0)
            + 2;
        let most = (LOOP_TRIPS.saturating_sub(step) / 2).max(1);
        let budget = loop_budget.map_or(most, |b| b.max(1));
        let params = buffer(device, "sweep params", 32, U::UNIFORM | U::COPY_DST);
        let sources = buffer(
            device,
            "batch sources",
            4 * lanes_total,
            U::STORAGE | U::COPY_DST,
        );
        let width = limits.max_texture_dimension_2d.min(1 << 14);
        let width_log2 = 31 - width.leading_zeros();
        let width = 1u32 << width_log2;
        let recs = sweep_records(tables, &orderings(solver));
        let record_texels = recs.len() as u64;
        let records = u32::try_from(recs.len() / (2 * DIRECTIONS)).map_err(|_| {
            GpuError::TooLarge(format!("{} stencil records do not fit 32-bit indices", recs.len()))
        })?;
        let rows = |texels: u64| -> Result<u32> {
            let h = texels.div_ceil(width as u64).max(1);
            if h > limits.max_texture_dimension_2d as u64 {
                return Err(GpuError::TooLarge(format!(
                    "{texels} texels do not fit a texture of {width} × {}",
                    limits.max_texture_dimension_2d
                )));
            }
            Ok(h as u32)
        };
        let record_rows = rows(record_texels)?;
        let mut words: Vec<u32> = recs.iter().flatten().copied().collect();
        words.resize(record_rows as usize * width as usize * 4, 0);
        use wgpu::util::DeviceExt;
        let record_tex = device.create_texture_with_data(
            queue,
            &wgpu::TextureDescriptor {
                label: Some("sweep records"),
                size: wgpu::Extent3d {
                    width,
                    height: record_rows,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Uint,
                usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&words),
        );
        let dist = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sweep distances"),
            size: wgpu::Extent3d {
                width,
                height: rows(lanes_total * n as u64)?,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let state = buffer(device, "group states", 16 * groups, U::STORAGE);
        let record_view = record_tex.create_view(&Default::default());
        let dist_view = dist.create_view(&Default::default());
        let group0 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("fim sweep mesh"),
            layout: &bgl0,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&record_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: sources.as_entire_binding(),
                },
            ],
        });
        let group1 = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("fim sweep batch"),
            layout: &bgl1,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&dist_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: state.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: ctrl.as_entire_binding(),
                },
            ],
        });
        Ok(Sweep {
            fill: pipeline(device, &layout, &module, "fill"),
            seed: pipeline(device, &layout, &module, "seed"),
            run: pipeline(device, &layout, &module, "run"),
            params,
            sources,
            ctrl: ctrl.clone(),
            records,
            budget,
            width_log2,
            dist,
            group0,
            group1,
        })
    }

    /// Uploads a batch's sources (`lanes`: whole tiles, unused lanes `u32::MAX`) and records its
    /// initialisation.
    pub(crate) fn start(
        &self,
        queue: &wgpu::Queue,
        enc: &mut wgpu::CommandEncoder,
        lanes: &[u32],
        n: usize,
    ) {
        let groups = (lanes.len() / LANES) as u32;
        let params = Params {
            n: n as u32,
            groups,
            records: self.records,
            directions: 2 * DIRECTIONS as u32,
            budget: self.budget,
            width_log2: self.width_log2,
            _pad: [0; 2],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        queue.write_buffer(&self.sources, 0, bytemuck::cast_slice(lanes));
        enc.clear_buffer(&self.ctrl, 0, None);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim sweep start"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        let pairs = groups as u64 * (n * LANES) as u64;
        let (gx, gy) = groups_2d(pairs.div_ceil(64) as u32);
        pass.set_pipeline(&self.fill);
        pass.dispatch_workgroups(gx, gy, 1);
        let (gx, gy) = groups_2d(groups);
        pass.set_pipeline(&self.seed);
        pass.dispatch_workgroups(gx, gy, 1);
    }

    /// Records `count` dispatches of `run` for `groups` (each group spends its budget of loop
    /// trips or converges).
    pub(crate) fn encode_iterations(
        &self,
        enc: &mut wgpu::CommandEncoder,
        groups: u32,
        count: u32,
    ) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim sweep iterations"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        pass.set_pipeline(&self.run);
        let (gx, gy) = groups_2d(groups);
        for _ in 0..count {
            pass.dispatch_workgroups(gx, gy, 1);
        }
    }

    /// Records the copy of the first `pairs` distances into `out` (as the driver's buffer lays
    /// them out).
    pub(crate) fn copy_out(&self, enc: &mut wgpu::CommandEncoder, out: &wgpu::Buffer, pairs: u64) {
        let width = 1u64 << self.width_log2;
        let (full, rest) = (pairs / width, pairs % width);
        let copy = |enc: &mut wgpu::CommandEncoder, y: u64, w: u64, h: u64| {
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.dist,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: y as u32,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: out,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 4 * y * width,
                        bytes_per_row: Some(4 * width as u32),
                        rows_per_image: None,
                    },
                },
                wgpu::Extent3d {
                    width: w as u32,
                    height: h as u32,
                    depth_or_array_layers: 1,
                },
            );
        };
        if full > 0 {
            copy(enc, 0, width, full);
        }
        if rest > 0 {
            copy(enc, full, rest, 1);
        }
    }

    /// (sweeps, stencil solves ÷ 8 … as tile solves) once the control words say every group has
    /// converged; an error where the device's loop limit cut a dispatch short.
    pub(crate) fn converged(words: &[u32; CTRL_WORDS]) -> Result<Option<(u32, u64)>> {
        if words[CTRL_CUT] != 0 {
            return Err(GpuError::Wgpu(format!(
                "the sweep kernel's loop was cut short {} times (the driver's limit on loop trips per invocation; lower GpuFimOptions::loop_budget or use the Jacobi kernel)",
                words[CTRL_CUT]
            )));
        }
        Ok((words[CTRL_RUNNING] == 0).then(|| {
            let updates = words[CTRL_UPDATES_LO] as u64 | (words[CTRL_UPDATES_HI] as u64) << 32;
            (words[CTRL_SWEEPS], updates)
        }))
    }
}
