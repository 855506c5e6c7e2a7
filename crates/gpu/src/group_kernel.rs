//! What the two subgroup kernels ([`crate::lanes`], [`crate::sweep`]) share: one workgroup per
//! group of [`LANES`] sources, three entry points (`fill` every pair of the batch unreached,
//! `seed` the sources and the groups' state, `run` a budget of loop trips per group), two bind
//! groups, and the same control words.

use crate::buffers::{groups_2d, pipeline};
use crate::error::{GpuError, Result};
use crate::fim::{CTRL_WORDS, LANES};

const CTRL_RUNNING: usize = 0;
const CTRL_ROUNDS: usize = 1;
const CTRL_UPDATES_LO: usize = 2;
const CTRL_UPDATES_HI: usize = 3;
const CTRL_CUT: usize = 4;

/// Why a subgroup kernel binding `storage_buffers` storage buffers and `storage_textures`
/// storage textures cannot run on `ctx`, if it cannot: it needs subgroup operations, subgroups of
/// at least [`LANES`] invocations (a workgroup of 8 must be one subgroup) and those bindings.
pub(crate) fn unsupported(
    ctx: &crate::GpuContext,
    storage_buffers: u32,
    storage_textures: u32,
) -> Option<String> {
    let name = &ctx.info.name;
    let limits = &ctx.limits;
    if !ctx.features.contains(wgpu::Features::SUBGROUP) {
        Some(format!("{name} has no subgroup operations"))
    } else if ctx.info.subgroup_min_size < LANES as u32 {
        Some(format!(
            "{name} has subgroups of {}, fewer than the {LANES} lanes of a group",
            ctx.info.subgroup_min_size
        ))
    } else if limits.max_storage_buffers_per_shader_stage < storage_buffers {
        Some(format!(
            "{name} allows {} storage buffers per shader stage, the kernel binds {storage_buffers}",
            limits.max_storage_buffers_per_shader_stage
        ))
    } else if limits.max_storage_textures_per_shader_stage < storage_textures {
        Some(format!(
            "{name} allows {} storage textures per shader stage, the kernel binds {storage_textures}",
            limits.max_storage_textures_per_shader_stage
        ))
    } else {
        None
    }
}

/// A subgroup kernel's pipelines and bind groups.
pub(crate) struct GroupKernel {
    name: &'static str,
    fill: wgpu::ComputePipeline,
    seed: wgpu::ComputePipeline,
    run: wgpu::ComputePipeline,
    group0: wgpu::BindGroup,
    group1: wgpu::BindGroup,
}

impl GroupKernel {
    /// The kernel `name` of `module` (entry points `fill`, `seed`, `run`) with its bind groups.
    pub(crate) fn new(
        name: &'static str,
        device: &wgpu::Device,
        layout: &wgpu::PipelineLayout,
        module: &wgpu::ShaderModule,
        group0: wgpu::BindGroup,
        group1: wgpu::BindGroup,
    ) -> Self {
        GroupKernel {
            name,
            fill: pipeline(device, layout, module, "fill"),
            seed: pipeline(device, layout, module, "seed"),
            run: pipeline(device, layout, module, "run"),
            group0,
            group1,
        }
    }

    fn pass<'e>(&self, enc: &'e mut wgpu::CommandEncoder, what: &str) -> wgpu::ComputePass<'e> {
        let label = format!("fim {} {what}", self.name);
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(&label),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, &self.group0, &[]);
        pass.set_bind_group(1, &self.group1, &[]);
        pass
    }

    /// Records a batch's start for `groups` groups of `n` vertices: `fill`, then `seed`.
    pub(crate) fn encode_start(&self, enc: &mut wgpu::CommandEncoder, groups: u32, n: usize) {
        let mut pass = self.pass(enc, "start");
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
        let mut pass = self.pass(enc, "iterations");
        pass.set_pipeline(&self.run);
        let (gx, gy) = groups_2d(groups);
        for _ in 0..count {
            pass.dispatch_workgroups(gx, gy, 1);
        }
    }

    /// (iterations or sweeps of the longest group, tile solves) once the control words say every
    /// group has converged; an error where the device's loop limit cut a dispatch short (the rows
    /// would be wrong).
    pub(crate) fn converged(&self, words: &[u32; CTRL_WORDS]) -> Result<Option<(u32, u64)>> {
        if words[CTRL_CUT] != 0 {
            return Err(GpuError::Wgpu(format!(
                "the {} kernel's loops were cut short {} times (the driver's limit on loop trips per invocation; lower GpuFimOptions::loop_budget or use the Jacobi kernel)",
                self.name, words[CTRL_CUT]
            )));
        }
        Ok((words[CTRL_RUNNING] == 0).then(|| {
            let updates = words[CTRL_UPDATES_LO] as u64 | (words[CTRL_UPDATES_HI] as u64) << 32;
            (words[CTRL_ROUNDS], updates)
        }))
    }
}
