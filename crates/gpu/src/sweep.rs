//! The sweep kernel (`shaders/fim_sweep.wgsl`): one subgroup per group of [`LANES`] sources
//! re-solves every vertex in place, one ordering of the mesh after another, until a sweep changes
//! nothing — ordered Gauss–Seidel sweeps (the fast sweeping method on triangulated surfaces: Qian,
//! Zhang & Zhao, SIAM J. Numer. Anal. 45(1), 2007) with the CPU engine's stencils and local
//! solver, and no active list.
//!
//! **Orderings.** The driver groups sources that are close on the mesh (`grouping.rs`), and
//! each group gets its own ordering: the order in which the CPU engine's fast marching from all
//! of the group's sources at once accepts the vertices ([`FimSolver::marching_order`]), so a sweep
//! in it carries every front outwards as fast marching would, and what is left to correct is
//! where the group's sources disagree. The first [`OWN_SWEEPS`] sweeps follow it; after that, odd
//! sweeps take the mesh's fixed orderings in turn (the vertices by geodesic distance from one of
//! [`DIRECTIONS`] reference vertices spread by farthest-point sampling, forwards and backwards),
//! which bound the sweeps of a group whose sources lie far apart. Measured on a CPU model of the
//! kernel (5k creature, every 6th group): fixed orderings alone 21.1 sweeps per group (max 26); a
//! breadth-first ordering from the group's first source, alternating with them, 14.5; the
//! marching order as above 6.2 (max 8). For 8 sources spread evenly over a 2k creature: 23.7
//! (fixed orderings alone 18.7).
//!
//! **Why on a software adapter.** lavapipe runs a subgroup as one SIMD vector; it runs the
//! bookkeeping of an active list (per-lane masked loads and stores of values every lane shares,
//! both sides of each branch) far slower than the solver's arithmetic: doubling the lanes
//! kernel's stencil solves cost 5 %, doubling its activation step 56 %. Here every lane runs the
//! same loops over the same stencils: more solves, almost no bookkeeping. Three things made it
//! fast on llvmpipe, each measured: every table in a texture (an image load is one vector gather,
//! a storage-buffer load a loop over the lanes: 2× on the whole kernel); a vertex's stencils as
//! chains around its fan, so a stencil loads one new distance, not two; and the work done once per
//! vertex or per sweep in its own loop level (llvmpipe runs every branch whether a lane takes it
//! or not).
//!
//! **Loop budget.** A group pauses at a vertex boundary once it has spent its budget of loop
//! trips and the host re-dispatches until every group has converged: Mesa's llvmpipe silently
//! ends all loops of an invocation after [`crate::lanes::LOOP_TRIPS`] trips (see
//! [`crate::lanes`]). Should the limit still cut a dispatch short, the solve fails with an error
//! instead of returning wrong rows.

use isoscope_geodesic::{FimSolver, StencilTables};
use rayon::prelude::*;

use crate::buffers::{buffer, storage_entry, uniform_entry};
use crate::error::{GpuError, Result};
use crate::fim::LANES;
use crate::group_kernel::{self, GroupKernel};
use crate::lanes::LOOP_TRIPS;

/// The WGSL source of the sweep kernels.
pub const FIM_SWEEP_WGSL: &str = include_str!("../../../shaders/fim_sweep.wgsl");

/// Reference vertices of the fixed orderings (each swept forwards and backwards).
pub const DIRECTIONS: usize = 4;

/// Sweeps of a group in its own ordering before it alternates with the fixed orderings.
pub const OWN_SWEEPS: u32 = 6;

/// Device bytes per (source, vertex) pair besides the distance: a lane's share of its group's
/// own ordering (4 bytes per group and vertex), rounded up.
pub(crate) const EXTRA_BYTES_PER_PAIR: u64 = 1;

/// Storage buffers the kernel binds in one stage (its tables are textures).
const STORAGE_BINDINGS: u32 = 3;

/// Storage textures the kernel binds in one stage.
const STORAGE_TEXTURES: u32 = 3;

/// Widest texture row used (texels).
const MAX_WIDTH: u32 = 1 << 14;

/// Marks a record as a chain's start (see the shader's `records`).
const START: u32 = 1 << 31;

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    groups: u32,
    lists: u32,
    own_base: u32,
    budget: u32,
    width_log2: u32,
    own_sweeps: u32,
    _pad: u32,
}

/// Why the sweep kernel cannot run on `ctx` for `n` vertices, if it cannot: subgroup operations
/// with subgroups of at least [`LANES`] invocations, enough storage buffers and textures, vertex
/// ids below the chain-start bit, and the tables within one texture.
pub fn unsupported(ctx: &crate::GpuContext, n: usize) -> Option<String> {
    let name = &ctx.info.name;
    let limits = &ctx.limits;
    let width = texture_width(limits) as u64;
    // The largest table: the fixed orderings and one group's own ordering, or the records (about
    // 7 per vertex on a closed mesh; checked exactly when they are built).
    let rows = ((2 * DIRECTIONS as u64 + 1) * n as u64).div_ceil(width);
    if let Some(why) = group_kernel::unsupported(ctx, STORAGE_BINDINGS, STORAGE_TEXTURES) {
        Some(why)
    } else if n as u64 >= START as u64 {
        Some(format!("{n} vertices: records keep vertex ids in 31 bits"))
    } else if rows > limits.max_texture_dimension_2d as u64 {
        Some(format!(
            "the orderings of {n} vertices need {rows} rows of {width} texels, {name} allows {}",
            limits.max_texture_dimension_2d
        ))
    } else {
        None
    }
}

/// Texels per texture row: the widest power of two the device allows, at most [`MAX_WIDTH`].
fn texture_width(limits: &wgpu::Limits) -> u32 {
    let w = limits.max_texture_dimension_2d.clamp(1, MAX_WIDTH);
    1 << (31 - w.leading_zeros())
}

/// The fixed orderings of `solver`'s mesh: for each of [`DIRECTIONS`] reference vertices (the
/// first the farthest from vertex 0, each next the farthest from those before), the vertices by
/// geodesic distance from it (unreached ones last, ties by index), then the same backwards.
pub(crate) fn orderings(solver: &FimSolver) -> Vec<Vec<u32>> {
    let n = solver.vertex_count();
    if n == 0 {
        return vec![Vec::new(); 2 * DIRECTIONS];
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

/// A chain of stencils: its first vertex, then per step the next vertex and the stencil's frame.
pub(crate) type Chain = (u32, Vec<(u32, [f32; 3])>);

/// A vertex's stencils as chains of the vertices they read: consecutive stencils of a chain
/// share a vertex (around a fan of triangles, (n0, n1), (n1, n2), …), so a sweep loads one
/// distance per stencil. Each chain is its first vertex, then per step the next vertex and the
/// frame (edge, along, height) of the stencil from the one before it, oriented so that x1 is the
/// one before.
pub(crate) fn chains(tables: &StencilTables, v: usize) -> Vec<Chain> {
    let range = tables.stencil_offsets[v] as usize..tables.stencil_offsets[v + 1] as usize;
    let mut unused: Vec<usize> = range.collect();
    let mut out = Vec::new();
    let odd = |unused: &[usize], x: u32| {
        unused
            .iter()
            .map(|&s| tables.stencil_inputs[s].iter().filter(|&&y| y == x).count())
            .sum::<usize>()
            % 2
            == 1
    };
    while let Some(&any) = unused.first() {
        // Start where a chain must end (an odd number of stencils left there), else anywhere.
        let first = unused
            .iter()
            .flat_map(|&s| tables.stencil_inputs[s])
            .find(|&x| odd(&unused, x))
            .unwrap_or(tables.stencil_inputs[any][0]);
        let mut at = first;
        let mut steps = Vec::new();
        while let Some(i) = unused
            .iter()
            .position(|&s| tables.stencil_inputs[s].contains(&at))
        {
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

/// Every vertex's records, 4 words each (the shader's `records`), and where each vertex's head
/// is: per chain ([`chains`]) a start, then per step the next vertex and the frame as f32 bits;
/// the vertex's first start is its head (vertex, tolerance, number of records). A vertex no
/// stencil updates gets a head that reads itself.
pub(crate) fn vertex_records(tables: &StencilTables) -> (Vec<[u32; 4]>, Vec<u32>) {
    let n = tables.tolerance.len();
    let mut records = Vec::new();
    let mut heads = Vec::with_capacity(n);
    for v in 0..n {
        let head = records.len();
        heads.push(head as u32);
        let (vid, tol) = (v as u32, tables.tolerance[v].to_bits());
        for (first, steps) in chains(tables, v) {
            records.push([first | START, vid, tol, 0]);
            for (x, [edge, along, height]) in steps {
                records.push([x, edge.to_bits(), along.to_bits(), height.to_bits()]);
            }
        }
        if records.len() == head {
            records.push([vid | START, vid, tol, 0]);
        }
        records[head][3] = (records.len() - head) as u32;
    }
    (records, heads)
}

/// A 2D texture of `rows` rows of `width` texels.
fn texture(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    rows: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height: rows,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A compute-stage storage-texture layout entry.
fn storage_texture_entry(
    binding: u32,
    format: wgpu::TextureFormat,
    access: wgpu::StorageTextureAccess,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access,
            format,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        count: None,
    }
}

/// The sweep kernel's pipelines, textures and bind groups, for the largest batch.
pub(crate) struct Sweep {
    /// Its pipelines and bind groups (the iterations are dispatched through them).
    pub(crate) kernel: GroupKernel,
    params: wgpu::Buffer,
    sources: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    /// The fixed orderings, then each group's own ordering, as head texels.
    orders: wgpu::Texture,
    /// The distances, texel (g·n + v)·8 + lane.
    dist: wgpu::Texture,
    /// Where each vertex's head is in the records.
    heads: Vec<u32>,
    /// The CPU engine's solver, whose fast marching orders each group's own sweeps.
    solver: FimSolver,
    /// First row of the groups' own orderings in `orders`.
    own_row: u32,
    width_log2: u32,
    /// Loop trips of a group per dispatch.
    budget: u32,
}

impl Sweep {
    /// Compiles the kernels and builds the tables and textures for `lanes_total` sources,
    /// binding the driver's control buffer.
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
        use wgpu::StorageTextureAccess as A;
        use wgpu::TextureFormat as F;
        use wgpu::TextureUsages as T;
        let n = tables.tolerance.len();
        let width = texture_width(limits);
        let width_log2 = width.trailing_zeros();
        let rows = |texels: u64, what: &str| -> Result<u32> {
            let r = texels.div_ceil(width as u64).max(1);
            if r > limits.max_texture_dimension_2d as u64 {
                return Err(GpuError::TooLarge(format!(
                    "the sweep kernel's {what} need {r} rows of {width} texels; the device allows {}",
                    limits.max_texture_dimension_2d
                )));
            }
            Ok(r as u32)
        };
        let (records, heads) = vertex_records(tables);
        let record_rows = rows(records.len() as u64, "stencil records")?;
        let groups = lanes_total / LANES as u64;
        let lists = orderings(solver);
        let own_row = rows((lists.len() * n) as u64, "orderings")?;
        let order_rows = own_row + rows(groups * n as u64, "orderings")?;
        rows(order_rows as u64 * width as u64, "orderings")?;
        let dist_rows = rows(lanes_total * n as u64, "distances")?;

        let mut words: Vec<u32> = records.iter().flatten().copied().collect();
        words.resize(record_rows as usize * width as usize * 4, 0);
        let record_tex = texture(
            device,
            "sweep records",
            width,
            record_rows,
            F::Rgba32Uint,
            T::STORAGE_BINDING | T::COPY_DST,
        );
        write_rows(queue, &record_tex, 0, width, 16, &words);
        let orders = texture(
            device,
            "sweep orderings",
            width,
            order_rows,
            F::R32Uint,
            T::STORAGE_BINDING | T::COPY_DST,
        );
        let mut fixed: Vec<u32> = lists.iter().flatten().map(|&v| heads[v as usize]).collect();
        fixed.resize(own_row as usize * width as usize, 0);
        write_rows(queue, &orders, 0, width, 4, &fixed);
        let dist = texture(
            device,
            "sweep distances",
            width,
            dist_rows,
            F::R32Float,
            T::STORAGE_BINDING | T::COPY_SRC,
        );

        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fim_sweep.wgsl"),
            source: wgpu::ShaderSource::Wgsl(FIM_SWEEP_WGSL.into()),
        });
        let bgl0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim sweep mesh"),
            entries: &[
                uniform_entry(0),
                storage_texture_entry(1, F::Rgba32Uint, A::ReadOnly),
                storage_texture_entry(2, F::R32Uint, A::ReadOnly),
                storage_entry(3, true),
            ],
        });
        let bgl1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim sweep batch"),
            entries: &[
                storage_texture_entry(0, F::R32Float, A::ReadWrite),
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
        // A group pauses at the first vertex boundary after its budget: one vertex's trips and
        // the end of a sweep beyond it. Half the limit is kept in reserve.
        let step = records
            .iter()
            .filter(|r| r[0] & START != 0 && r[3] != 0)
            .map(|r| r[3] + 1)
            .max()
            .unwrap_or(1)
            + 1;
        let most = (LOOP_TRIPS.saturating_sub(step) / 2).max(1);
        let budget = loop_budget.map_or(most, |b| b.max(1));
        let params = buffer(device, "sweep params", 32, U::UNIFORM | U::COPY_DST);
        let sources = buffer(
            device,
            "batch sources",
            4 * lanes_total,
            U::STORAGE | U::COPY_DST,
        );
        let state = buffer(device, "group states", 16 * groups, U::STORAGE);
        let record_view = record_tex.create_view(&Default::default());
        let order_view = orders.create_view(&Default::default());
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
                    resource: wgpu::BindingResource::TextureView(&order_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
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
            kernel: GroupKernel::new("sweep", device, &layout, &module, group0, group1),
            params,
            sources,
            ctrl: ctrl.clone(),
            orders,
            dist,
            heads,
            solver: solver.clone(),
            own_row,
            width_log2,
            budget,
        })
    }

    /// Uploads a batch's sources (`lanes`: whole tiles, unused lanes `u32::MAX`) and the groups'
    /// own orderings, and records the batch's initialisation.
    pub(crate) fn start(&self, queue: &wgpu::Queue, enc: &mut wgpu::CommandEncoder, lanes: &[u32]) {
        let n = self.heads.len();
        let groups = (lanes.len() / LANES) as u32;
        let width = 1usize << self.width_log2;
        // Each group's own ordering: fast marching from all its sources at once.
        let per_group: Vec<Vec<u32>> = lanes
            .par_chunks(LANES)
            .map(|tile| {
                let used: Vec<u32> = tile.iter().copied().filter(|&s| s != u32::MAX).collect();
                let order = if used.is_empty() {
                    (0..n as u32).collect()
                } else {
                    self.solver.marching_order(&used)
                };
                order.into_iter().map(|v| self.heads[v as usize]).collect()
            })
            .collect();
        let mut own: Vec<u32> = per_group.concat();
        own.resize(own.len().div_ceil(width).max(1) * width, 0);
        write_rows(queue, &self.orders, self.own_row, width as u32, 4, &own);
        let params = Params {
            n: n as u32,
            groups,
            lists: 2 * DIRECTIONS as u32,
            own_base: self.own_row << self.width_log2,
            budget: self.budget,
            width_log2: self.width_log2,
            own_sweeps: OWN_SWEEPS,
            _pad: 0,
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        queue.write_buffer(&self.sources, 0, bytemuck::cast_slice(lanes));
        enc.clear_buffer(&self.ctrl, 0, None);
        self.kernel.encode_start(enc, groups, n);
    }

    /// Records the copy of the first `pairs` distances into `out`, laid out as the driver's
    /// distance buffer (tile-major, 8 lanes per vertex).
    pub(crate) fn copy_out(&self, enc: &mut wgpu::CommandEncoder, out: &wgpu::Buffer, pairs: u64) {
        let width = 1u64 << self.width_log2;
        let (full, rest) = (pairs / width, pairs % width);
        let mut copy = |y: u64, w: u64, h: u64| {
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
            copy(0, width, full);
        }
        if rest > 0 {
            copy(full, rest, 1);
        }
    }
}

/// Writes whole rows of `texels` (each `texel_bytes` wide) into `tex` from row `row`.
fn write_rows<T: bytemuck::Pod>(
    queue: &wgpu::Queue,
    tex: &wgpu::Texture,
    row: u32,
    width: u32,
    texel_bytes: u32,
    texels: &[T],
) {
    let bytes: &[u8] = bytemuck::cast_slice(texels);
    let rows = (bytes.len() / (width * texel_bytes) as usize) as u32;
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d { x: 0, y: row, z: 0 },
            aspect: wgpu::TextureAspect::All,
        },
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(width * texel_bytes),
            rows_per_image: None,
        },
        wgpu::Extent3d {
            width,
            height: rows,
            depth_or_array_layers: 1,
        },
    );
}
