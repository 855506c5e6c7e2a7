//! The geodesic engines behind one choice ([`Backend`]) and one object ([`DistanceEngine`]) that
//! hands out distance rows: the CPU's fast marching, FIM or Dijkstra, or the GPU engine, with
//! `auto` falling back from the GPU to the CPU.

use isoscope_geodesic::{FimSolver, LANES, dijkstra_rows};
use isoscope_gpu::{AdapterChoice, GpuContext, GpuFim, GpuFimOptions, GpuKernel};
use isoscope_mesh::{Topology, TriMesh};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Which engine computes geodesic distances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Fast Iterative Method, batched over sources (accurate; the GPU engine's reference).
    Fim,
    /// The FIM stencils and local solver in fast-marching order, one source at a time (as
    /// accurate as `fim` on every mesh measured, and faster on the CPU; all pairs reuse symmetry:
    /// each pair from one march, the matrix exactly symmetric). The default.
    #[default]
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

impl Backend {
    /// Every backend's name, as the CLI and Python spell it.
    pub const NAMES: [&'static str; 5] = ["fim", "fmm", "dijkstra", "gpu", "auto"];

    /// The name of this backend.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Fim => "fim",
            Backend::Fmm => "fmm",
            Backend::Dijkstra => "dijkstra",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Backend {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        Ok(match s {
            "fim" => Backend::Fim,
            "fmm" => Backend::Fmm,
            "dijkstra" => Backend::Dijkstra,
            "gpu" => Backend::Gpu,
            "auto" => Backend::Auto,
            other => {
                return Err(Error::Invalid(format!(
                    "backend {other:?}: one of {}",
                    Backend::NAMES.join(", ")
                )));
            }
        })
    }
}

/// Whether a hardware GPU opens (what `auto` runs on), found out once per process.
pub fn hardware_gpu_present() -> bool {
    static PRESENT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *PRESENT.get_or_init(|| GpuContext::new(AdapterChoice::Hardware).is_ok())
}

/// The GPU engine's kernel, as chosen by a user.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GpuKernelChoice {
    /// `sweep` on a software adapter, `jacobi` otherwise.
    #[default]
    Auto,
    /// Whole-batch Jacobi iterations, parallel over every active (vertex, source).
    Jacobi,
    /// A subgroup per 8 sources running the CPU engine's Gauss–Seidel sweeps.
    Lanes,
    /// A subgroup per 8 nearby sources sweeping every vertex in their fast-marching order.
    Sweep,
}

impl From<GpuKernelChoice> for GpuKernel {
    fn from(k: GpuKernelChoice) -> Self {
        match k {
            GpuKernelChoice::Auto => GpuKernel::Auto,
            GpuKernelChoice::Jacobi => GpuKernel::Jacobi,
            GpuKernelChoice::Lanes => GpuKernel::Lanes,
            GpuKernelChoice::Sweep => GpuKernel::Sweep,
        }
    }
}

/// How distances are computed: the engine and its settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DistanceOptions {
    /// The engine.
    pub backend: Backend,
    /// GPU backends: at most this many sources per batch (None: as many as the device allows).
    pub gpu_batch: Option<usize>,
    /// GPU backends: the kernel.
    pub gpu_kernel: GpuKernelChoice,
}

/// The engine opened for one mesh: a CPU backend, or the GPU engine (which keeps its device and
/// buffers between calls).
pub enum DistanceEngine<'a> {
    /// A CPU backend (never `gpu` or `auto`).
    Cpu {
        /// Which one.
        backend: Backend,
        /// The mesh (for Dijkstra).
        mesh: &'a TriMesh,
        /// Its connectivity (for Dijkstra).
        topology: &'a Topology,
        /// The FIM stencils (fast marching, FIM).
        solver: &'a FimSolver,
    },
    /// The GPU engine.
    Gpu {
        /// The engine with its device.
        gpu: Box<GpuFim>,
        /// Whether a failure falls back to the CPU (`auto`).
        fallback: bool,
        /// The mesh.
        mesh: &'a TriMesh,
        /// Its connectivity.
        topology: &'a Topology,
        /// The FIM stencils, for the fallback.
        solver: &'a FimSolver,
    },
}

impl<'a> DistanceEngine<'a> {
    /// Opens the engine of `options` for a mesh; `auto` without a hardware GPU is the CPU's fast
    /// marching, with a warning.
    pub fn open(
        options: &DistanceOptions,
        mesh: &'a TriMesh,
        topology: &'a Topology,
        solver: &'a FimSolver,
    ) -> Result<Self> {
        let backend = options.backend;
        let choice = match backend {
            Backend::Gpu => AdapterChoice::Any,
            Backend::Auto => AdapterChoice::Hardware,
            cpu => {
                return Ok(DistanceEngine::Cpu {
                    backend: cpu,
                    mesh,
                    topology,
                    solver,
                });
            }
        };
        let fallback = backend == Backend::Auto;
        let opened = GpuContext::new(choice).and_then(|gctx| {
            if gctx.is_software() {
                tracing::warn!(
                    "{} is a software adapter: expect it to be slower than the CPU engine (backend fmm)",
                    gctx.describe()
                );
            }
            let gpu_options = GpuFimOptions {
                max_batch: options.gpu_batch,
                kernel: options.gpu_kernel.into(),
                ..Default::default()
            };
            GpuFim::new(gctx, solver, gpu_options)
        });
        match opened {
            Ok(gpu) => {
                tracing::info!(
                    "GPU engine on {} ({} kernel, {} sources per batch)",
                    gpu.context().describe(),
                    gpu.kernel().name(),
                    gpu.batch_size()
                );
                Ok(DistanceEngine::Gpu {
                    gpu: Box::new(gpu),
                    fallback,
                    mesh,
                    topology,
                    solver,
                })
            }
            Err(e) if fallback => {
                tracing::warn!("no usable hardware GPU ({e}); using the CPU engine (fmm)");
                Ok(DistanceEngine::Cpu {
                    backend: Backend::Fmm,
                    mesh,
                    topology,
                    solver,
                })
            }
            Err(e) => Err(Error::Gpu(e)),
        }
    }

    /// Rows per block when streaming with `threads` CPU workers.
    pub fn block_rows(&self, threads: usize) -> usize {
        match self {
            DistanceEngine::Cpu { .. } => LANES * threads * 8,
            DistanceEngine::Gpu { gpu, .. } => gpu.batch_size() * 2,
        }
    }

    /// What computes the rows, for reports.
    pub fn describe(&self) -> String {
        match self {
            DistanceEngine::Cpu { backend, .. } => backend.name().to_string(),
            DistanceEngine::Gpu { gpu, .. } => format!(
                "gpu: {} ({} kernel)",
                gpu.context().info.name,
                gpu.kernel().name()
            ),
        }
    }

    /// The solver whose fast marching makes all pairs by symmetric reuse (the `fmm` backend).
    pub fn symmetric_reuse(&self) -> Option<&'a FimSolver> {
        match self {
            DistanceEngine::Cpu {
                backend: Backend::Fmm,
                solver,
                ..
            } => Some(solver),
            _ => None,
        }
    }

    /// Distance rows from `sources`, each handed to `sink` with its position in `sources` as it
    /// is ready: the GPU solves them in one run (batched by locality, so its rows are the ones an
    /// in-memory run gives), the CPU in blocks of `block` rows. Under `auto`, a GPU failure
    /// switches to the CPU engine (fmm), which then hands over every row again, with a warning.
    pub fn stream(
        &mut self,
        sources: &[u32],
        block: usize,
        tick: &(dyn Fn(usize) + Sync),
        sink: &mut dyn FnMut(usize, &[f32]) -> Result<()>,
    ) -> Result<()> {
        match self {
            DistanceEngine::Cpu {
                backend,
                mesh,
                topology,
                solver,
            } => {
                let (n, block) = (solver.vertex_count(), block.max(1));
                for (b, chunk) in sources.chunks(block).enumerate() {
                    let rows = cpu_rows(*backend, mesh, topology, solver, chunk, tick);
                    for (i, row) in rows.chunks_exact(n.max(1)).enumerate() {
                        sink(b * block + i, row)?;
                    }
                }
                Ok(())
            }
            DistanceEngine::Gpu {
                gpu,
                fallback,
                mesh,
                topology,
                solver,
            } => {
                let n = gpu.vertex_count();
                let mut failed = None;
                let done = gpu.solve_rows_with(sources, |positions, rows| {
                    for (&p, row) in positions.iter().zip(rows.chunks_exact(n)) {
                        if let Err(e) = sink(p, row) {
                            let message = e.to_string();
                            failed = Some(e);
                            return Err(isoscope_gpu::GpuError::Wgpu(message));
                        }
                    }
                    tick(positions.len());
                    Ok(())
                });
                if let Some(e) = failed {
                    return Err(e);
                }
                match done {
                    Ok(_) => Ok(()),
                    Err(e) if *fallback => {
                        tracing::warn!("the GPU failed ({e}); continuing on the CPU engine (fmm)");
                        *self = DistanceEngine::Cpu {
                            backend: Backend::Fmm,
                            mesh,
                            topology,
                            solver,
                        };
                        self.stream(sources, block, tick, sink)
                    }
                    Err(e) => Err(Error::Gpu(e)),
                }
            }
        }
    }

    /// Distance rows from `sources` (`sources.len() × n`, row-major). Under `auto`, a GPU failure
    /// switches to the CPU engine (fmm) for the rest of the run, with a warning.
    pub fn rows(&mut self, sources: &[u32], tick: &(dyn Fn(usize) + Sync)) -> Result<Vec<f32>> {
        let n = match self {
            // The CPU's rows in one block, with no second copy of the matrix.
            DistanceEngine::Cpu {
                backend,
                mesh,
                topology,
                solver,
            } => {
                return Ok(cpu_rows(*backend, mesh, topology, solver, sources, tick));
            }
            DistanceEngine::Gpu { gpu, .. } => gpu.vertex_count(),
        };
        let mut out = vec![0.0f32; sources.len() * n];
        self.stream(sources, sources.len(), tick, &mut |p, row| {
            out[p * n..(p + 1) * n].copy_from_slice(row);
            Ok(())
        })?;
        Ok(out)
    }
}

/// Distance rows from `sources` with a CPU backend.
fn cpu_rows(
    backend: Backend,
    mesh: &TriMesh,
    topology: &Topology,
    solver: &FimSolver,
    sources: &[u32],
    tick: &(dyn Fn(usize) + Sync),
) -> Vec<f32> {
    match backend {
        // The GPU backends reach here only as the fallback, which is fmm.
        Backend::Fmm | Backend::Gpu | Backend::Auto => {
            let mut out = vec![0.0f32; sources.len() * solver.vertex_count()];
            solver.marching_rows_into(sources, &mut out, tick);
            out
        }
        Backend::Dijkstra => {
            let out = dijkstra_rows(mesh, topology, sources);
            tick(sources.len());
            out
        }
        Backend::Fim => {
            let mut out = vec![0.0f32; sources.len() * solver.vertex_count()];
            solver.solve_rows_into(sources, &mut out, tick);
            out
        }
    }
}
