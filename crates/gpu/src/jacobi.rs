//! The Jacobi kernel (`shaders/fim.wgsl`): one invocation per active (tile, lane), three
//! dispatches per iteration, the active list rebuilt on the device with indirect dispatch.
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
//! other lanes, so the result is bit-for-bit the same for every batch size, grouping and run; the
//! in-place scheme converges in fewer iterations but not reproducibly. Measured on lavapipe (5k
//! creature, all pairs), the layouts tried: one (source, vertex) pair per invocation in random
//! order, pulling, 67 s; the same pushing from changed pairs with `atomicMin` candidates, 108 s
//! (more atomics, no fewer stencils); tiles of 8 lanes, 53.8 s. Every invocation does the same
//! kind of work and the work of an iteration spreads over the whole device, which is what a GPU
//! with thousands of threads wants; on lavapipe the lanes kernel is faster (see [`crate::lanes`]).

use isoscope_geodesic::StencilTables;

use crate::buffers::{
    bind_group, buffer, groups_2d, pipeline, storage_entry, uniform_entry, upload,
};
use crate::fim::{CTRL_WORDS, LANES, WORKGROUP};

/// The WGSL source of the Jacobi kernels.
pub const FIM_WGSL: &str = include_str!("../../../shaders/fim.wgsl");

/// Device bytes per (source, vertex) pair besides the distance: pending value, and a lane's share
/// of its tile's mask, stamp and two list entries.
pub(crate) const EXTRA_BYTES_PER_PAIR: u64 = 6;

const CTRL_ITER: usize = 2;
const CTRL_CURRENT: usize = 3;
const CTRL_UPDATES_LO: usize = 4;
const CTRL_UPDATES_HI: usize = 5;

#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
struct Params {
    n: u32,
    groups: u32,
    tiles: u32,
    _pad: u32,
}

/// The Jacobi kernel's pipelines, buffers and bind groups, for the largest batch.
pub(crate) struct Jacobi {
    begin: wgpu::ComputePipeline,
    fill: wgpu::ComputePipeline,
    seed: wgpu::ComputePipeline,
    solve: wgpu::ComputePipeline,
    commit: wgpu::ComputePipeline,
    advance: wgpu::ComputePipeline,
    params: wgpu::Buffer,
    sources: wgpu::Buffer,
    mask: wgpu::Buffer,
    stamp: wgpu::Buffer,
    args: wgpu::Buffer,
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
    /// Parity bind groups: [0] reads list 0 and fills list 1, [1] the reverse.
    group2: [wgpu::BindGroup; 2],
    /// The indirect arguments, bound only for `advance`.
    group3: wgpu::BindGroup,
}

impl Jacobi {
    /// Compiles the kernels and allocates the buffers for `lanes_total` sources of `n` vertices,
    /// binding the driver's distance and control buffers.
    pub(crate) fn new(
        device: &wgpu::Device,
        tables: &StencilTables,
        lanes_total: u64,
        dist: &wgpu::Buffer,
        ctrl: &wgpu::Buffer,
    ) -> Self {
        let n = tables.tolerance.len() as u64;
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

        use wgpu::BufferUsages as U;
        let tiles = lanes_total / LANES as u64 * n;
        let pairs = lanes_total * n;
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
        let pending = buffer(device, "pending", 4 * pairs, U::STORAGE);
        let mask = buffer(device, "masks", 4 * tiles, U::STORAGE | U::COPY_DST);
        let stamp = buffer(device, "stamps", 4 * tiles, U::STORAGE | U::COPY_DST);
        let list0 = buffer(device, "list 0", 4 * tiles, U::STORAGE);
        let list1 = buffer(device, "list 1", 4 * tiles, U::STORAGE);
        let args = buffer(device, "dispatch args", 16, U::STORAGE | U::INDIRECT);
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
            &[dist, &pending, &mask, &stamp, ctrl],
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
        let p = |entry| pipeline(device, &layout, &module, entry);
        Jacobi {
            begin: p("begin"),
            fill: p("fill"),
            seed: p("seed"),
            solve: p("solve"),
            commit: p("commit"),
            advance: pipeline(device, &layout_advance, &module, "advance"),
            params,
            sources,
            mask,
            stamp,
            args,
            group0,
            group1,
            group2,
            group3,
        }
    }

    /// Uploads a batch's sources (`lanes`: whole tiles, unused lanes `u32::MAX`) and records its
    /// initialisation: control words, distances, masks, stamps, seeds, first list.
    pub(crate) fn start(
        &self,
        queue: &wgpu::Queue,
        enc: &mut wgpu::CommandEncoder,
        lanes: &[u32],
        n: usize,
    ) {
        let groups = lanes.len() / LANES;
        let params = Params {
            n: n as u32,
            groups: groups as u32,
            tiles: (groups * n) as u32,
            _pad: 0,
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        queue.write_buffer(&self.sources, 0, bytemuck::cast_slice(lanes));
        let tiles = (groups * n) as u64;
        enc.clear_buffer(&self.stamp, 0, Some(4 * tiles.max(1)));
        enc.clear_buffer(&self.mask, 0, Some(4 * tiles.max(1)));
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim start"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        pass.set_bind_group(2, &self.group2[1], &[]);
        pass.set_bind_group(3, &self.group3, &[]);
        pass.set_pipeline(&self.begin);
        pass.dispatch_workgroups(1, 1, 1);
        let (gx, gy) = groups_2d((tiles * LANES as u64).div_ceil(WORKGROUP as u64) as u32);
        pass.set_pipeline(&self.fill);
        pass.dispatch_workgroups(gx, gy, 1);
        pass.set_pipeline(&self.seed);
        pass.dispatch_workgroups(((groups * LANES) as u32).div_ceil(WORKGROUP), 1, 1);
        pass.set_pipeline(&self.advance);
        pass.dispatch_workgroups(1, 1, 1);
    }

    /// Records `count` iterations (an even number, starting from list 0 as every chunk does).
    pub(crate) fn encode_iterations(&self, enc: &mut wgpu::CommandEncoder, count: u32) {
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("fim iterations"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        for it in 0..count.next_multiple_of(2) {
            pass.set_bind_group(2, &self.group2[(it % 2) as usize], &[]);
            pass.set_pipeline(&self.solve);
            pass.dispatch_workgroups_indirect(&self.args, 0);
            pass.set_pipeline(&self.commit);
            pass.dispatch_workgroups_indirect(&self.args, 0);
            pass.set_pipeline(&self.advance);
            pass.set_bind_group(3, &self.group3, &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
    }

    /// (iterations, tile solves) once the control words say the batch has converged.
    pub(crate) fn converged(words: &[u32; CTRL_WORDS]) -> Option<(u32, u64)> {
        // Converged when the list for the next iteration is empty.
        (words[CTRL_CURRENT] == 0).then(|| {
            let updates = words[CTRL_UPDATES_LO] as u64 | (words[CTRL_UPDATES_HI] as u64) << 32;
            (words[CTRL_ITER].saturating_sub(1), updates)
        })
    }
}
