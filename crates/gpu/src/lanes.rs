//! The lanes kernel (`shaders/fim_lanes.wgsl`): one subgroup per group of [`LANES`] sources runs
//! the CPU engine's active-list algorithm in lock step, a lane per source, many groups at once.
//!
//! A workgroup is one group of 8 sources: its 8 invocations sweep the group's active vertices in
//! increasing index order (a bitmap scan), re-solve them in place (Gauss–Seidel, as the CPU engine
//! does) and activate the readers of the vertices where lanes converged; the lanes agree on the
//! group's active masks and lists through `subgroupBallot`, and share each stencil's words through
//! `subgroupBroadcast`, so no barrier and no atomic is needed inside a group. A lane's updates are
//! its own active vertices in increasing order reading its own values, so its results do not
//! depend on the batch or on which sources share its group.
//!
//! A dispatch of `run` lets every group spend a budget of loop trips and pause between two steps
//! (its position in the sweep or in the readers kept in its state words), and the host
//! re-dispatches until every group has converged. The budget is there because Mesa's llvmpipe
//! silently ends all loops of an invocation once they have run [`LOOP_TRIPS`] times in all (found
//! when rows came back unreached: a whole batch in one dispatch stopped after about 17 iterations);
//! on a GPU it bounds the time of a dispatch under a desktop watchdog as well. llvmpipe runs both
//! sides of every branch under a lane mask, so the shader charges a trip for each loop in code no
//! lane runs, and half the limit is kept in reserve. Should the limit still cut a dispatch short,
//! the loop ends without having set its exit flag and the solve fails with an error instead of
//! returning wrong rows (tested with a budget beyond the limit).
//!
//! Against the Jacobi kernel ([`crate::jacobi`]), measured on lavapipe (`benches/gpu.rs`, 5k
//! creature, all pairs): 27 s against 53 s. It does the CPU engine's work in the CPU engine's order
//! (in-place sweeps, which converge in fewer passes than Jacobi steps; an activation re-solves only
//! the stencils that read the converged vertex), one dispatch per budget instead of three per
//! iteration, and no atomics. On a GPU
//! a group's sweep is sequential and only [`LANES`] invocations share a subgroup, so the Jacobi
//! kernel stays the default there until measured (see [`crate::GpuKernel`]). On lavapipe the sweep
//! kernel ([`crate::sweep`]), which keeps no active list at all, is faster still and the default.

use isoscope_geodesic::StencilTables;
use isoscope_geodesic::local_solver::CornerGeometry;

use crate::buffers::{bind_group, buffer, storage_entry, uniform_entry, upload};
use crate::fim::LANES;
use crate::group_kernel::{self, GroupKernel};

/// The WGSL source of the lanes kernels.
pub const FIM_LANES_WGSL: &str = include_str!("../../../shaders/fim_lanes.wgsl");

/// Device bytes per (source, vertex) pair besides the distance: a lane's share of its tile's mask
/// and converged-list entry.
pub(crate) const EXTRA_BYTES_PER_PAIR: u64 = 1;

/// Loop trips llvmpipe allows one invocation in all its loops before it ends them silently
/// (Mesa's `LP_MAX_TGSI_LOOP_ITERATIONS`); a group pauses before it spends this many.
pub const LOOP_TRIPS: u32 = 65535;

/// Loop trips the shader charges for the loops of branches not taken (its `SPARE`): llvmpipe
/// runs both sides of every branch under a lane mask, and a loop no lane enters still costs a trip.
const SPARE: u32 = 12;

/// Storage buffers the kernel binds in one stage.
const STORAGE_BINDINGS: u32 = 12;

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    groups: u32,
    words: u32,
    budget: u32,
}

/// Why the lanes kernel cannot run on `ctx` for `n` vertices, if it cannot: it needs subgroup
/// operations with subgroups of at least [`LANES`] invocations (a workgroup of 8 must be one
/// subgroup), enough storage bindings, and vertex ids that fit the converged list's 24 bits.
pub fn unsupported(ctx: &crate::GpuContext, n: usize) -> Option<String> {
    group_kernel::unsupported(ctx, STORAGE_BINDINGS, 0).or_else(|| {
        (n >= 1 << 24)
            .then(|| format!("{n} vertices: the converged list keeps vertex ids in 24 bits"))
    })
}

/// The stencils that read each vertex, as the shader walks them: (run offsets, readers). A run is
/// a vertex w with stencils that read u; the runs of u are `reader_offsets[u]..reader_offsets[u +
/// 1]`, in ascending w. `readers` holds every run h as two words, w and where its stencil ids
/// start in `readers` (they end where run h + 1's start: a last, empty run closes the table),
/// then the stencil ids.
pub(crate) fn readers(tables: &StencilTables) -> (Vec<u32>, Vec<u32>) {
    let n = tables.tolerance.len();
    let mut lists: Vec<Vec<[u32; 2]>> = vec![Vec::new(); n];
    for w in 0..n {
        let range = tables.stencil_offsets[w] as usize..tables.stencil_offsets[w + 1] as usize;
        for sid in range {
            let [a, b] = tables.stencil_inputs[sid];
            lists[a as usize].push([w as u32, sid as u32]);
            if b != a {
                lists[b as usize].push([w as u32, sid as u32]);
            }
        }
    }
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0u32);
    let mut heads: Vec<(u32, u32)> = Vec::new();
    let mut ids: Vec<u32> = Vec::new();
    for mut l in lists {
        l.sort_unstable();
        for run in l.chunk_by(|x, y| x[0] == y[0]) {
            heads.push((run[0][0], ids.len() as u32));
            ids.extend(run.iter().map(|e| e[1]));
        }
        offsets.push(heads.len() as u32);
    }
    heads.push((0, ids.len() as u32));
    let base = 2 * heads.len() as u32;
    let mut table = Vec::with_capacity(2 * heads.len() + ids.len());
    for (w, start) in heads {
        table.push(w);
        table.push(base + start);
    }
    table.extend(ids);
    (offsets, table)
}

/// Each stencil in the shader's 8 words: the vertices it reads, its frame and the CPU engine's
/// derived geometry (the same f32 values, so both solve with the same numbers).
pub(crate) fn stencil_records(tables: &StencilTables) -> Vec<[u32; 8]> {
    tables
        .stencil_inputs
        .iter()
        .zip(&tables.stencil_frames)
        .map(|(&[a, b], &[edge, along, height, _])| {
            let g = CornerGeometry::from_frame(edge, along, height);
            [
                a,
                b,
                g.edge.to_bits(),
                g.along.to_bits(),
                g.height.to_bits(),
                g.inv_edge.to_bits(),
                g.d1.to_bits(),
                g.d2.to_bits(),
            ]
        })
        .collect()
}

/// The lanes kernel's pipelines, buffers and bind groups, for the largest batch.
pub(crate) struct Lanes {
    /// Its pipelines and bind groups (the iterations are dispatched through them).
    pub(crate) kernel: GroupKernel,
    params: wgpu::Buffer,
    sources: wgpu::Buffer,
    ctrl: wgpu::Buffer,
    /// Loop trips of a group per dispatch.
    budget: u32,
}

impl Lanes {
    /// Compiles the kernels and allocates the buffers for `lanes_total` sources of `n` vertices,
    /// binding the driver's distance and control buffers.
    pub(crate) fn new(
        device: &wgpu::Device,
        tables: &StencilTables,
        lanes_total: u64,
        dist: &wgpu::Buffer,
        ctrl: &wgpu::Buffer,
        loop_budget: Option<u32>,
    ) -> Self {
        let n = tables.tolerance.len() as u64;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("fim_lanes.wgsl"),
            source: wgpu::ShaderSource::Wgsl(FIM_LANES_WGSL.into()),
        });
        let bgl0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim lanes mesh"),
            entries: &[
                uniform_entry(0),
                storage_entry(1, true),
                storage_entry(2, true),
                storage_entry(3, true),
                storage_entry(4, true),
                storage_entry(5, true),
                storage_entry(6, true),
            ],
        });
        let bgl1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("fim lanes batch"),
            entries: &(0..6).map(|i| storage_entry(i, false)).collect::<Vec<_>>(),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fim lanes"),
            bind_group_layouts: &[Some(&bgl0), Some(&bgl1)],
            immediate_size: 0,
        });
        use wgpu::BufferUsages as U;
        let groups = lanes_total / LANES as u64;
        let tiles = groups * n;
        let words = n.div_ceil(32);
        let (reader_offsets, readers) = readers(tables);
        // The most loop trips one step of a group can take (see `sweep_vertex` and
        // `wake_readers` in the shader); a group pauses once it has spent the rest of the budget.
        let step = (0..n as usize)
            .map(|v| {
                let stencils = tables.stencil_offsets[v + 1] - tables.stencil_offsets[v];
                let (h0, h1) = (reader_offsets[v] as usize, reader_offsets[v + 1] as usize);
                let runs = (h1 - h0) as u32;
                let ids = readers[2 * h1 + 1] - readers[2 * h0 + 1];
                (2 + SPARE + stencils).max(3 + SPARE + 3 * runs + ids) + 1 + SPARE
            })
            .max()
            .unwrap_or(0);
        // Half kept in reserve against a miscount of the trips llvmpipe charges (a version that
        // counted no trips for masked loops and kept a quarter lost rows at 5k).
        let most = (LOOP_TRIPS.saturating_sub(step) / 2).max(1);
        let budget = loop_budget.map_or(most, |b| b.max(1));
        let params = buffer(device, "lanes params", 16, U::UNIFORM | U::COPY_DST);
        let sources = buffer(
            device,
            "batch sources",
            4 * lanes_total,
            U::STORAGE | U::COPY_DST,
        );
        let offsets = upload(device, "stencil offsets", &tables.stencil_offsets);
        let records = upload(device, "stencils", &stencil_records(tables));
        let reader_offsets = upload(device, "reader offsets", &reader_offsets);
        let readers = upload(device, "readers", &readers);
        let tolerance = upload(device, "tolerance", &tables.tolerance);
        let mask = buffer(device, "masks", 4 * tiles, U::STORAGE);
        let bits = buffer(device, "active bitmaps", 4 * groups * 2 * words, U::STORAGE);
        let conv = buffer(device, "converged lists", 4 * tiles, U::STORAGE);
        let state = buffer(device, "group states", 32 * groups, U::STORAGE);
        let group0 = bind_group(
            device,
            &bgl0,
            "fim lanes mesh",
            &[
                &params,
                &offsets,
                &records,
                &reader_offsets,
                &readers,
                &tolerance,
                &sources,
            ],
        );
        let group1 = bind_group(
            device,
            &bgl1,
            "fim lanes batch",
            &[dist, &mask, &bits, &conv, &state, ctrl],
        );
        Lanes {
            kernel: GroupKernel::new("lanes", device, &layout, &module, group0, group1),
            params,
            sources,
            ctrl: ctrl.clone(),
            budget,
        }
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
            words: n.div_ceil(32) as u32,
            budget: self.budget,
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        queue.write_buffer(&self.sources, 0, bytemuck::cast_slice(lanes));
        enc.clear_buffer(&self.ctrl, 0, None);
        self.kernel.encode_start(enc, groups, n);
    }
}
