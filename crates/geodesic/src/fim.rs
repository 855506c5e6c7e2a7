//! The Fast Iterative Method on triangle meshes (Fu, Jeong, Pan, Kirby & Whitaker, SIAM J. Sci.
//! Comput. 33(5), 2011: the FIM active-list algorithm on triangle meshes), for many sources at once.
//!
//! Scheme. Every vertex v holds one value per source lane. Its update is the minimum of the local
//! solver ((LS), [`crate::local_solver`]) over its incident triangles, where a corner whose angle
//! is obtuse is replaced by two virtual triangles found by unfolding ([`crate::unfold`]). An active
//! list holds the vertices whose value may still fall. Each iteration:
//! 1. every active (vertex, lane) is updated in place, the vertices in increasing index order (a
//!    Gauss–Seidel sweep over the active list); a lane whose change is below ε_v (the convergence
//!    test, ε_v = `tolerance` × the mean length of the edges at v) is removed at v;
//! 2. for every lane that converged at v, each vertex w with a stencil reading v (its neighbours,
//!    and vertices that reach v through an unfolded obtuse corner) where that lane is inactive is
//!    re-solved from those stencils; if its value falls, the lane is activated at w (the paper's
//!    "add neighbours" step).
//!
//! The default triangle update goes beyond the paper: where the two known values are consistent
//! with a point source unfolded into the triangle's plane, the value is the distance to that
//! virtual source (exact on developable regions), else the edge updates (see [`LocalSolver`]).
//!
//! Lanes are independent: a lane's updates are its own active vertices in index order reading its
//! own values, so they never depend on which other sources share the batch; a batch runs on one
//! thread, so results are bit-identical for any batch size and any thread count (tested).

use isoscope_mesh::{Topology, TriMesh};
use rayon::prelude::*;

use crate::error::Result;
use crate::local_solver::{
    CornerFrames, CornerGeometry, UNREACHED, update_lanes, update_virtual_source_edge_lanes,
    update_virtual_source_lanes,
};
use crate::matrix::DistanceMatrix;
use crate::unfold::unfold_obtuse;

/// Sources per batch: one update serves this many sources (8 × f32 = one 256-bit vector).
pub const LANES: usize = 8;

/// Settings of the FIM solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FimOptions {
    /// Convergence threshold relative to the mean edge length at each vertex.
    pub tolerance: f32,
    /// Split obtuse corners by unfolding (off only for comparisons).
    pub unfold_obtuse: bool,
    /// The triangle update.
    pub solver: LocalSolver,
}

/// Which triangle update the solver uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LocalSolver {
    /// Fu et al.'s (LS): a planar front through the edge, edge updates as fallback.
    PlaneWave,
    /// The front of an unfolded point source where one exists, (LS) otherwise.
    VirtualSource,
    /// The front of an unfolded point source where one exists, the edge updates otherwise
    /// (default: the same accuracy as `VirtualSource` on every fixture, at fewer operations).
    VirtualSourceEdge,
}

impl Default for FimOptions {
    fn default() -> Self {
        FimOptions {
            tolerance: 1e-5,
            unfold_obtuse: true,
            solver: LocalSolver::VirtualSourceEdge,
        }
    }
}

/// One local-solver stencil of a vertex: the two vertices it reads and the geometry.
#[derive(Debug, Clone, Copy)]
struct Stencil {
    a: u32,
    b: u32,
    g: CornerGeometry,
}

/// Stencils per block of the fast-marching order: sixteen lanes hold all the stencils reading a
/// vertex on all but a few vertices of a mesh (interior vertices have 12–16).
pub(crate) const MARCH_WIDTH: usize = 16;

/// [`MARCH_WIDTH`] (dependent vertex, stencil) pairs of one vertex, laid out for vectorised
/// evaluation by the fast-marching order; unused slots have `w == n`, a sentinel slot whose value
/// no update beats.
#[derive(Debug, Clone, Copy)]
#[repr(align(64))]
pub(crate) struct MarchBlock {
    pub(crate) w: [u32; MARCH_WIDTH],
    pub(crate) a: [u32; MARCH_WIDTH],
    pub(crate) b: [u32; MARCH_WIDTH],
    pub(crate) g: CornerFrames<MARCH_WIDTH>,
}

/// A [`FimSolver`]'s precomputed problem as flat arrays ([`FimSolver::tables`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StencilTables {
    /// Stencils of vertex v: `stencil_offsets[v]..stencil_offsets[v + 1]` (n + 1 entries).
    pub stencil_offsets: Vec<u32>,
    /// The two vertices (x1, x2) each stencil reads.
    pub stencil_inputs: Vec<[u32; 2]>,
    /// Each stencil's frame: edge length, along, height (see [`CornerGeometry`]), 0.
    pub stencil_frames: Vec<[f32; 4]>,
    /// Vertices with a stencil that reads vertex u: `dependents[dependent_offsets[u]..dependent_offsets[u + 1]]`.
    pub dependent_offsets: Vec<u32>,
    /// See `dependent_offsets`; each vertex once, ascending.
    pub dependents: Vec<u32>,
    /// Convergence tolerance of each vertex (absolute, in mesh units).
    pub tolerance: Vec<f32>,
}

/// Statistics of a solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FimStats {
    /// Iterations until every lane converged (largest over batches).
    pub iterations: usize,
    /// (vertex, batch) updates computed: full re-solves of active vertices plus activations.
    pub updates: u64,
    /// (vertex, batch) activations by a converged neighbour (included in `updates`).
    pub activations: u64,
}

impl FimStats {
    /// The statistics of two solves together.
    pub fn merge(self, other: FimStats) -> FimStats {
        FimStats {
            iterations: self.iterations.max(other.iterations),
            updates: self.updates + other.updates,
            activations: self.activations + other.activations,
        }
    }
}

/// A FIM solver built once per mesh; serves any number of source batches.
#[derive(Debug, Clone)]
pub struct FimSolver {
    pub(crate) n: usize,
    offsets: Vec<u32>,
    stencils: Vec<Stencil>,
    pub(crate) neighbours: isoscope_mesh::Csr,
    /// For each vertex u, the stencils (of other vertices w) that read u, grouped by w:
    /// `dependents[u]` lists (w, stencil index) sorted by w.
    dep_offsets: Vec<u32>,
    dependents: Vec<(u32, u32)>,
    eps: Vec<f32>,
    /// Morton code of each vertex, to batch nearby sources together.
    locality: Vec<u64>,
    /// The dependents of each vertex in blocks of [`MARCH_WIDTH`], for [`FimSolver::solve_marching`].
    pub(crate) march_offsets: Vec<u32>,
    pub(crate) march_blocks: Vec<MarchBlock>,
    obtuse_split: usize,
    obtuse_kept: usize,
    solver: LocalSolver,
}

impl FimSolver {
    /// Precomputes the stencils (with unfolded obtuse corners) and tolerances of `mesh`.
    pub fn new(mesh: &TriMesh, topo: &Topology, options: FimOptions) -> Self {
        let n = mesh.vertex_count();
        let mut per_vertex: Vec<Vec<Stencil>> = vec![Vec::new(); n];
        let (mut split, mut kept) = (0, 0);
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for i in 0..3 {
                let (c, a, b) = (tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3]);
                let pc = mesh.positions[c as usize];
                let pa = mesh.positions[a as usize];
                let pb = mesh.positions[b as usize];
                let obtuse = (pa[0] - pc[0]) * (pb[0] - pc[0])
                    + (pa[1] - pc[1]) * (pb[1] - pc[1])
                    + (pa[2] - pc[2]) * (pb[2] - pc[2])
                    < 0.0;
                if obtuse && options.unfold_obtuse {
                    if let Some((r, [a2, b2, c2, r2])) =
                        unfold_obtuse(mesh, topo, t as u32, c, a, b)
                    {
                        per_vertex[c as usize].push(Stencil {
                            a,
                            b: r,
                            g: CornerGeometry::new(a2, r2, c2),
                        });
                        per_vertex[c as usize].push(Stencil {
                            a: r,
                            b,
                            g: CornerGeometry::new(r2, b2, c2),
                        });
                        split += 1;
                        continue;
                    }
                    kept += 1;
                }
                per_vertex[c as usize].push(Stencil {
                    a,
                    b,
                    g: CornerGeometry::new(pa, pb, pc),
                });
            }
        }
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0u32);
        let mut stencils = Vec::new();
        for s in per_vertex {
            stencils.extend(s);
            offsets.push(stencils.len() as u32);
        }
        let mut pairs: Vec<(u32, u32, u32)> = Vec::with_capacity(stencils.len() * 2);
        for w in 0..n {
            for sid in offsets[w]..offsets[w + 1] {
                let st = &stencils[sid as usize];
                pairs.push((st.a, w as u32, sid));
                if st.b != st.a {
                    pairs.push((st.b, w as u32, sid));
                }
            }
        }
        pairs.sort_unstable();
        let mut dep_offsets = vec![0u32; n + 1];
        for &(u, _, _) in &pairs {
            dep_offsets[u as usize + 1] += 1;
        }
        for i in 0..n {
            dep_offsets[i + 1] += dep_offsets[i];
        }
        let dependents: Vec<(u32, u32)> = pairs.iter().map(|&(_, w, sid)| (w, sid)).collect();
        let mut march_offsets = Vec::with_capacity(n + 1);
        let mut march_blocks = Vec::new();
        march_offsets.push(0u32);
        for u in 0..n {
            let deps = &dependents[dep_offsets[u] as usize..dep_offsets[u + 1] as usize];
            for chunk in deps.chunks(MARCH_WIDTH) {
                let mut blk = MarchBlock {
                    w: [n as u32; MARCH_WIDTH],
                    a: [0; MARCH_WIDTH],
                    b: [0; MARCH_WIDTH],
                    g: CornerFrames::default(),
                };
                for (k, &(w, sid)) in chunk.iter().enumerate() {
                    let st = &stencils[sid as usize];
                    blk.w[k] = w;
                    blk.a[k] = st.a;
                    blk.b[k] = st.b;
                    blk.g.set(k, &st.g);
                }
                march_blocks.push(blk);
            }
            march_offsets.push(march_blocks.len() as u32);
        }
        let eps = (0..n)
            .map(|v| {
                let nb = topo.vertex_vertices.row(v);
                let p = mesh.positions[v];
                let mean = nb
                    .iter()
                    .map(|&w| {
                        let q = mesh.positions[w as usize];
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt()
                    })
                    .sum::<f64>()
                    / nb.len().max(1) as f64;
                (mean * options.tolerance as f64) as f32
            })
            .collect();
        tracing::debug!(
            vertices = n,
            obtuse_split = split,
            obtuse_unsplit = kept,
            "FIM solver built"
        );
        FimSolver {
            n,
            offsets,
            stencils,
            neighbours: topo.vertex_vertices.clone(),
            dep_offsets,
            dependents,
            eps,
            march_offsets,
            march_blocks,
            locality: morton_order(mesh),
            obtuse_split: split,
            obtuse_kept: kept,
            solver: options.solver,
        }
    }

    /// The solver's stencils, dependents and tolerances as flat arrays, for an engine that runs
    /// the same discrete problem elsewhere (the GPU engine).
    pub fn tables(&self) -> StencilTables {
        let mut dependent_offsets = Vec::with_capacity(self.n + 1);
        dependent_offsets.push(0u32);
        let mut dependents: Vec<u32> = Vec::new();
        for u in 0..self.n {
            let start = dependents.len();
            let deps =
                &self.dependents[self.dep_offsets[u] as usize..self.dep_offsets[u + 1] as usize];
            for &(w, _) in deps {
                if dependents.len() == start || dependents.last() != Some(&w) {
                    dependents.push(w);
                }
            }
            dependent_offsets.push(dependents.len() as u32);
        }
        StencilTables {
            stencil_offsets: self.offsets.clone(),
            stencil_inputs: self.stencils.iter().map(|s| [s.a, s.b]).collect(),
            stencil_frames: self
                .stencils
                .iter()
                .map(|s| [s.g.edge, s.g.along, s.g.height, 0.0])
                .collect(),
            dependent_offsets,
            dependents,
            tolerance: self.eps.clone(),
        }
    }

    /// The positions of `sources` reordered so that nearby sources come together (by the Morton
    /// code of their vertex, ties by position): the grouping the batched solvers use.
    pub fn locality_order(&self, sources: &[u32]) -> Vec<usize> {
        let mut order: Vec<usize> = (0..sources.len()).collect();
        order.sort_by_key(|&i| (self.locality[sources[i] as usize], i));
        order
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.n
    }

    /// Obtuse corners split by unfolding, and those left whole (no vertex found in the section).
    pub fn obtuse_corners(&self) -> (usize, usize) {
        (self.obtuse_split, self.obtuse_kept)
    }

    /// One stencil's update of all lanes into `q`.
    #[inline(always)]
    fn stencil_update(&self, st: &Stencil, values: &[[f32; LANES]], q: &mut [f32; LANES]) {
        match self.solver {
            LocalSolver::PlaneWave => {
                update_lanes(&st.g, &values[st.a as usize], &values[st.b as usize], q)
            }
            LocalSolver::VirtualSource => update_virtual_source_lanes(
                &st.g,
                &values[st.a as usize],
                &values[st.b as usize],
                q,
            ),
            LocalSolver::VirtualSourceEdge => update_virtual_source_edge_lanes(
                &st.g,
                &values[st.a as usize],
                &values[st.b as usize],
                q,
            ),
        }
    }

    /// The minimum of all stencils of `v` over all lanes.
    #[inline(always)]
    fn solve_vertex(&self, values: &[[f32; LANES]], v: usize) -> [f32; LANES] {
        let mut q = [UNREACHED; LANES];
        for st in &self.stencils[self.offsets[v] as usize..self.offsets[v + 1] as usize] {
            self.stencil_update(st, values, &mut q);
        }
        q
    }

    /// Distances from up to [`LANES`] sources: row `k` of `out` (length `sources.len() × n`)
    /// receives the distances from `sources[k]`; unreachable vertices get `f32::INFINITY`.
    pub fn solve_batch(&self, sources: &[u32], out: &mut [f32]) -> FimStats {
        self.solve_batch_dispatch(sources, out, true)
    }

    /// Runs the batch with 256-bit vectors where the CPU has AVX2 (same IEEE operations per lane,
    /// no fused multiply-add, so the results are bit-identical to the baseline path).
    fn solve_batch_dispatch(&self, sources: &[u32], out: &mut [f32], allow_avx2: bool) -> FimStats {
        #[cfg(target_arch = "x86_64")]
        if allow_avx2 && std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.solve_batch_avx2(sources, out) };
        }
        let _ = allow_avx2;
        self.solve_batch_body(sources, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn solve_batch_avx2(&self, sources: &[u32], out: &mut [f32]) -> FimStats {
        self.solve_batch_body(sources, out)
    }

    #[inline(always)]
    fn solve_batch_body(&self, sources: &[u32], out: &mut [f32]) -> FimStats {
        assert!(sources.len() <= LANES, "at most {LANES} sources per batch");
        assert_eq!(out.len(), sources.len() * self.n);
        let n = self.n;
        let mut values = vec![[UNREACHED; LANES]; n];
        let mut mask = vec![0u32; n];
        let mut list: Vec<u32> = Vec::new();
        for (k, &s) in sources.iter().enumerate() {
            values[s as usize][k] = 0.0;
        }
        for (k, &s) in sources.iter().enumerate() {
            for &w in self.neighbours.row(s as usize) {
                if values[w as usize][k] > 0.0 {
                    if mask[w as usize] == 0 {
                        list.push(w);
                    }
                    mask[w as usize] |= 1 << k;
                }
            }
        }
        let mut stats = FimStats::default();
        let mut converged: Vec<(u32, u32)> = Vec::new();
        let mut candidates: Vec<(u32, u32, [f32; LANES])> = Vec::new();
        let mut in_next = vec![false; n];
        while !list.is_empty() {
            stats.iterations += 1;
            stats.updates += list.len() as u64;
            // Phase 1: Gauss–Seidel update of the active (vertex, lane) pairs in increasing vertex
            // order, in place. A lane's sequence of updates is its own active vertices in that
            // order, reading its own values, so it does not depend on the other lanes.
            list.sort_unstable();
            converged.clear();
            for &v in &list {
                let q = self.solve_vertex(&values, v as usize);
                let v = v as usize;
                let m = mask[v];
                let mut done = 0u32;
                for k in 0..LANES {
                    if m & (1 << k) == 0 {
                        continue;
                    }
                    let old = values[v][k];
                    if q[k] < old {
                        values[v][k] = q[k];
                    }
                    if q[k] >= old - self.eps[v] {
                        done |= 1 << k;
                    }
                }
                if done != 0 {
                    mask[v] &= !done;
                    converged.push((v as u32, done));
                }
            }
            // Phase 2: vertices whose stencils read a vertex where lanes converged, re-solved from
            // those stencils only (the values after phase 1); lanes that fall are activated.
            candidates.clear();
            for &(v, done) in &converged {
                let deps = &self.dependents[self.dep_offsets[v as usize] as usize
                    ..self.dep_offsets[v as usize + 1] as usize];
                let mut i = 0;
                while i < deps.len() {
                    let w = deps[i].0;
                    let mut j = i;
                    while j < deps.len() && deps[j].0 == w {
                        j += 1;
                    }
                    // Lanes where w is inactive. Not only where w is above v: the virtual-source
                    // update is not causal (a stencil can give w less than one of its inputs, when
                    // w is nearer the unfolded source than that input), so w below v may still fall.
                    let lanes = done & !mask[w as usize];
                    if lanes != 0 {
                        let mut q = [UNREACHED; LANES];
                        for &(_, sid) in &deps[i..j] {
                            let st = &self.stencils[sid as usize];
                            self.stencil_update(st, &values, &mut q);
                        }
                        let mut improve = 0u32;
                        for k in 0..LANES {
                            if lanes & (1 << k) != 0 && q[k] < values[w as usize][k] {
                                improve |= 1 << k;
                            }
                        }
                        if improve != 0 {
                            candidates.push((w, improve, q));
                        }
                    }
                    i = j;
                }
            }
            stats.updates += candidates.len() as u64;
            stats.activations += candidates.len() as u64;
            // Next list: still-active vertices in order, then newly activated ones.
            let mut next: Vec<u32> = Vec::with_capacity(list.len() + candidates.len());
            for &v in &list {
                if mask[v as usize] != 0 && !in_next[v as usize] {
                    in_next[v as usize] = true;
                    next.push(v);
                }
            }
            for &(w, improve, q) in &candidates {
                let wv = &mut values[w as usize];
                for k in 0..LANES {
                    if improve & (1 << k) != 0 && q[k] < wv[k] {
                        wv[k] = q[k];
                    }
                }
                mask[w as usize] |= improve;
                if !in_next[w as usize] {
                    in_next[w as usize] = true;
                    next.push(w);
                }
            }
            for &v in &next {
                in_next[v as usize] = false;
            }
            list = next;
        }
        for (k, row) in out.chunks_exact_mut(n).enumerate() {
            for (d, v) in row.iter_mut().zip(&values) {
                *d = if v[k] >= UNREACHED {
                    f32::INFINITY
                } else {
                    v[k]
                };
            }
        }
        stats
    }

    /// The symmetrised all-pairs matrix (D + Dᵀ)/2, refused up front when it does not fit in
    /// memory; `progress` is called with the number of rows finished.
    pub fn all_pairs(&self, progress: &(dyn Fn(usize) + Sync)) -> Result<DistanceMatrix> {
        let n = self.n;
        let mut d = DistanceMatrix::zeros(n, n)?;
        let all: Vec<u32> = (0..n as u32).collect();
        self.solve_rows_into(&all, d.as_mut_slice(), progress);
        d.symmetrize();
        Ok(d)
    }

    /// [`FimSolver::solve_batch`] on the baseline (non-AVX2) path, for testing that both agree.
    #[doc(hidden)]
    pub fn solve_batch_baseline(&self, sources: &[u32], out: &mut [f32]) -> FimStats {
        self.solve_batch_dispatch(sources, out, false)
    }

    /// Distances from every source in `sources`, row by row (`sources.len() × n`), spread over
    /// the current rayon pool in batches of [`LANES`].
    pub fn solve_rows(&self, sources: &[u32]) -> (Vec<f32>, FimStats) {
        let mut out = vec![0.0f32; sources.len() * self.n];
        let stats = self.solve_rows_into(sources, &mut out, &|_| {});
        (out, stats)
    }

    /// Like [`FimSolver::solve_rows`] into a caller's buffer; `progress` is called with the number
    /// of rows finished by each batch.
    pub fn solve_rows_into(
        &self,
        sources: &[u32],
        out: &mut [f32],
        progress: &(dyn Fn(usize) + Sync),
    ) -> FimStats {
        let n = self.n;
        assert_eq!(out.len(), sources.len() * n);
        // Batch nearby sources together: their fronts overlap, so one sweep of the active list
        // serves all lanes. Lanes are independent, so the grouping changes speed, never results.
        let order = self.locality_order(sources);
        // Rows are computed in super-blocks (a few batches per thread) and scattered to their
        // places, so the extra memory is one super-block, not a second matrix.
        let block = LANES * 8 * rayon::current_num_threads().max(1);
        let mut scratch = vec![0.0f32; block.min(sources.len()) * n];
        let mut stats = FimStats::default();
        for group in order.chunks(block) {
            let batch_sources: Vec<u32> = group.iter().map(|&i| sources[i]).collect();
            let rows = &mut scratch[..group.len() * n];
            let s = rows
                .par_chunks_mut(LANES * n)
                .zip(batch_sources.par_chunks(LANES))
                .map(|(b, batch)| {
                    let s = self.solve_batch(batch, b);
                    progress(batch.len());
                    s
                })
                .reduce(FimStats::default, FimStats::merge);
            stats = stats.merge(s);
            for (r, &i) in group.iter().enumerate() {
                out[i * n..(i + 1) * n].copy_from_slice(&rows[r * n..(r + 1) * n]);
            }
        }
        stats
    }
}

/// A Morton (Z-order) code of each vertex position: vertices close in space get close codes.
fn morton_order(mesh: &TriMesh) -> Vec<u64> {
    let bb = mesh.bbox();
    let ext = (0..3)
        .map(|k| bb.max[k] - bb.min[k])
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    let spread = |mut x: u64| {
        // Interleave the low 21 bits of x with two zero bits between each.
        x &= 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f00000000ffff;
        x = (x | (x << 16)) & 0x1f0000ff0000ff;
        x = (x | (x << 8)) & 0x100f00f00f00f00f;
        x = (x | (x << 4)) & 0x10c30c30c30c30c3;
        (x | (x << 2)) & 0x1249249249249249
    };
    mesh.positions
        .iter()
        .map(|p| {
            let q = |k: usize| {
                (((p[k] - bb.min[k]) / ext) * 2_097_151.0).clamp(0.0, 2_097_151.0) as u64
            };
            spread(q(0)) | (spread(q(1)) << 1) | (spread(q(2)) << 2)
        })
        .collect()
}
