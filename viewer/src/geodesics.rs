//! Live geodesics for the viewer: the distance field from the clicked vertices, on the GPU FIM
//! engine when the viewer runs on a real GPU (sharing its device) and on the CPU engine (one
//! fast-marching-order pass per source) otherwise.

use std::sync::{Arc, Mutex};

use anyhow::{Result, anyhow};
use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_gpu::{GpuContext, GpuFim, GpuFimOptions};
use isoscope_mesh::{Topology, TriMesh};
use rayon::prelude::*;

/// The engine that answers clicks on one shape.
#[derive(Clone)]
pub enum LiveEngine {
    /// The CPU FIM engine's stencils, solved in fast-marching order.
    Cpu(Arc<FimSolver>),
    /// The GPU FIM engine on the viewer's device (adapter name).
    Gpu(Arc<Mutex<GpuFim>>, String),
}

impl LiveEngine {
    /// The engine for a mesh: on `gpu` when given (a hardware adapter), else the CPU.
    pub fn new(mesh: &TriMesh, topology: &Topology, gpu: Option<&GpuContext>) -> Result<Self> {
        let solver = FimSolver::new(mesh, topology, FimOptions::default());
        if let Some(ctx) = gpu {
            let options = GpuFimOptions {
                max_batch: Some(8),
                ..GpuFimOptions::default()
            };
            match GpuFim::new(ctx.clone(), &solver, options) {
                Ok(g) => {
                    return Ok(LiveEngine::Gpu(
                        Arc::new(Mutex::new(g)),
                        ctx.info.name.clone(),
                    ));
                }
                Err(e) => tracing::warn!("GPU engine unavailable ({e}); live geodesics on the CPU"),
            }
        }
        Ok(LiveEngine::Cpu(Arc::new(solver)))
    }

    /// Which engine, for the UI.
    pub fn name(&self) -> String {
        match self {
            LiveEngine::Cpu(_) => "CPU FIM (fast-marching order)".into(),
            LiveEngine::Gpu(_, name) => format!("GPU FIM on {name}"),
        }
    }

    /// Distance from each vertex to the nearest of `sources`.
    pub fn field(&self, n: usize, sources: &[u32]) -> Result<Vec<f32>> {
        if sources.is_empty() {
            return Err(anyhow!("no source vertex"));
        }
        let rows: Vec<Vec<f32>> = match self {
            LiveEngine::Cpu(solver) => sources
                .par_iter()
                .map(|&s| {
                    let mut row = vec![0.0f32; n];
                    solver.solve_marching(s, &mut row);
                    row
                })
                .collect(),
            LiveEngine::Gpu(g, _) => {
                let mut g = g.lock().unwrap_or_else(|p| p.into_inner());
                let (flat, _) = g.solve_rows(sources)?;
                flat.chunks(n).map(<[f32]>::to_vec).collect()
            }
        };
        let mut out = rows[0].clone();
        for r in &rows[1..] {
            for (o, v) in out.iter_mut().zip(r) {
                *o = o.min(*v);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_sources_take_the_nearer() {
        let s = isoscope_mesh::shapes::build("plane", 12, 0.0).unwrap();
        let topo = Topology::build(&s.mesh);
        let e = LiveEngine::new(&s.mesh, &topo, None).unwrap();
        let n = s.mesh.vertex_count();
        let a = e.field(n, &[0]).unwrap();
        let b = e.field(n, &[(n - 1) as u32]).unwrap();
        let both = e.field(n, &[0, (n - 1) as u32]).unwrap();
        assert_eq!(a[0], 0.0);
        for i in 0..n {
            assert_eq!(both[i], a[i].min(b[i]));
        }
    }
}
