//! Fast marching for [`LANES`] nearby sources at once: one priority queue, one value per source
//! in each vertex's SIMD lanes, so every stencil load and queue operation serves all of them.
//!
//! The sources of a march are neighbours on the mesh ([`FimSolver::sweep_plan`] groups them), so
//! their fronts reach a vertex at nearly the same time. A vertex is queued by the largest of its
//! *pending* values (lanes that fell since it was last processed) — by then its other lanes have
//! mostly settled too — and processing it relaxes every stencil reading it in all lanes at once.
//! Where the lanes' orders disagree (near the sources, where fronts cross) a lane can still fall
//! after its vertex was processed: it becomes pending again and the vertex is processed once more
//! (1–3 % of the processings on 5k–7k meshes). The march is label-correcting: run to the end,
//! every lane is at the fixed point of the stencils, where no update lowers any value — the
//! values [`FimSolver::solve_rows`] converges to, which can be slightly below the single-source
//! march's (that one evaluates a stencil when either input is accepted, with the other's value as
//! it stands; mean difference below 10⁻⁴ relative on the BCICP remeshes).
//!
//! **Stopping early** (all pairs by symmetric reuse, as [`crate::fast_march`] does one source at a
//! time): the march of a group may stop once every vertex of sweep rank at least the group's
//! first is final in every lane. An update produces a value no smaller than the pending value it
//! comes from — the edge updates add a length, and the virtual-source value (the distance from
//! the unfolded point source, through the edge) exceeds both inputs where the updated corner is not
//! obtuse, and obtuse corners are unfolded into ones that are not — so a lane value no larger
//! than μ, the smallest pending value in the queue, cannot fall again (the tests compare stopped
//! marches with full ones bit for bit). The march counts the
//! required vertices processed with every lane reached, keeps M, the largest lane value of those,
//! and stops when all are counted and μ > M.

use rayon::prelude::*;

use crate::error::Result;
use crate::fim::{FimSolver, LANES, MARCH_WIDTH};
use crate::local_solver::{CornerGeometry, UNREACHED, update_virtual_source_edge_lanes};
use crate::matrix::DistanceMatrix;
use crate::trial_heap::TrialHeap;

/// One vertex's values, one lane per source, aligned for 256-bit loads.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Lanes([f32; LANES]);

/// One vertex's pending lanes: all bits set where the lane fell since the vertex was processed.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Mask([u32; LANES]);

/// Vertices looked at (breadth first from a group's first source) to fill the group.
const GROUP_SEARCH: usize = 96;

/// The order of an all-pairs computation by symmetric reuse: every vertex's sweep rank, and the
/// sources in groups of up to [`LANES`] mesh neighbours, each group marched together, its first
/// source the lowest ranked. Entry (i, j) of the matrix comes from the row of whichever of i, j
/// has the lower rank.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SweepPlan {
    /// Sweep rank of every vertex ([`FimSolver::sweep_ranks`]).
    pub rank: Vec<u32>,
    /// The groups' sources, in the order of their first sources' ranks.
    pub groups: Vec<Vec<u32>>,
}

/// A lane march's stop rule: the vertices of rank at least `from` must be final.
#[derive(Clone, Copy)]
struct LaneStop<'a> {
    rank: &'a [u32],
    from: u32,
}

/// The matrix's entries as a raw pointer shared by tasks that touch disjoint entries: the group
/// marches of [`FimSolver::marching_all_pairs_until`] (disjoint rows) and [`mirror_by_rank`].
struct SharedEntries(*mut f32);

// SAFETY: only dereferenced by the group marches, whose groups hold disjoint sources (so write
// disjoint rows), and by `mirror_by_rank`, whose tasks touch disjoint entries, each while the
// matrix is borrowed mutably for the whole parallel section.
unsafe impl Sync for SharedEntries {}

impl FimSolver {
    /// Distances from each of `sources` (at most [`LANES`]) into `out` (`sources.len() × n`,
    /// row-major), marched together to the end; returns the number of vertex processings.
    pub fn march_lanes(&self, sources: &[u32], out: &mut [f32]) -> usize {
        let n = self.n;
        assert_eq!(out.len(), sources.len() * n);
        let mut rows: Vec<&mut [f32]> = out.chunks_mut(n.max(1)).collect();
        self.lane_march(sources, &mut rows, None)
    }

    /// The groups and ranks of an all-pairs computation: the ranks are the sweep order of
    /// [`FimSolver::sweep_ranks`]; the first vertex of that order not yet grouped starts a group,
    /// filled with the nearest ungrouped vertices breadth first over the mesh's edges (at most
    /// `GROUP_SEARCH` looked at, so a group never strays far). So a group's first source has
    /// its lowest rank, and which of (i, j) and (j, i) is marched depends on the sweep alone, not
    /// on the grouping: on a mirror-symmetric mesh the matrix keeps the mirror symmetry.
    pub fn sweep_plan(&self) -> SweepPlan {
        let n = self.n;
        let rank = self.sweep_ranks();
        let mut order = vec![0u32; n];
        for (v, &r) in rank.iter().enumerate() {
            order[r as usize] = v as u32;
        }
        let mut grouped = vec![false; n];
        let mut seen = vec![u32::MAX; n];
        let mut groups = Vec::with_capacity(n.div_ceil(LANES));
        let mut queue = std::collections::VecDeque::new();
        for &u in &order {
            if grouped[u as usize] {
                continue;
            }
            let stamp = groups.len() as u32;
            let mut group = Vec::with_capacity(LANES);
            queue.clear();
            queue.push_back(u);
            seen[u as usize] = stamp;
            let mut looked = 0;
            while let Some(v) = queue.pop_front() {
                if !grouped[v as usize] {
                    grouped[v as usize] = true;
                    group.push(v);
                    if group.len() == LANES {
                        break;
                    }
                }
                looked += 1;
                if looked >= GROUP_SEARCH {
                    break;
                }
                for &w in self.neighbours.row(v as usize) {
                    if seen[w as usize] != stamp {
                        seen[w as usize] = stamp;
                        queue.push_back(w);
                    }
                }
            }
            groups.push(group);
        }
        SweepPlan { rank, groups }
    }

    /// The rows of `groups` (each a group of a [`SweepPlan`], `plan` its plan) by symmetric
    /// reuse: each group's march stops once every vertex of rank at least its first source's is
    /// final, so a row holds final values towards higher ranks only (the others are to be mirrored
    /// in from the transposed entries once every row is done, as
    /// [`crate::npy::mirror_file_by_rank`] does with `plan.rank`). `out` receives the rows
    /// concatenated in the groups' order; in parallel over groups; `progress` is called with the
    /// number of rows finished. Returns the number of vertex processings.
    pub fn lane_rows_reusing(
        &self,
        plan: &SweepPlan,
        groups: &[Vec<u32>],
        out: &mut [f32],
        progress: &(dyn Fn(usize) + Sync),
    ) -> u64 {
        let n = self.n;
        let total: usize = groups.iter().map(Vec::len).sum();
        assert_eq!(out.len(), total * n);
        let mut slices = Vec::with_capacity(groups.len());
        let mut rest = out;
        for g in groups {
            let (head, tail) = rest.split_at_mut(g.len() * n);
            slices.push(head);
            rest = tail;
        }
        slices
            .into_par_iter()
            .zip(groups.par_iter())
            .map(|(rows, g)| {
                let mut rows: Vec<&mut [f32]> = rows.chunks_mut(n.max(1)).collect();
                self.march_group(plan, g, &mut rows, progress)
            })
            .sum()
    }

    /// The all-pairs matrix by lane marches with symmetric reuse (see the module doc): exactly
    /// symmetric, refused up front when it does not fit in memory; `progress` is called with the
    /// number of rows finished. Returns the matrix and the number of vertex processings.
    pub fn marching_all_pairs(
        &self,
        progress: &(dyn Fn(usize) + Sync),
    ) -> Result<(DistanceMatrix, u64)> {
        let done = self.marching_all_pairs_until(progress, &|| false)?;
        Ok(done.expect("never stopped"))
    }

    /// [`FimSolver::marching_all_pairs`] asking `stop` between blocks of groups (a cancel button,
    /// Ctrl-C): None once it returned true.
    pub fn marching_all_pairs_until(
        &self,
        progress: &(dyn Fn(usize) + Sync),
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<(DistanceMatrix, u64)>> {
        // Allocated (or refused) before the planning's marches.
        let d = DistanceMatrix::zeros(self.n, self.n)?;
        let plan = self.sweep_plan();
        Ok(self.lane_all_pairs_until(&plan, d, progress, stop))
    }

    /// One group of `plan` marched with its stop rule into `rows`; `progress` is told its rows.
    fn march_group(
        &self,
        plan: &SweepPlan,
        group: &[u32],
        rows: &mut [&mut [f32]],
        progress: &(dyn Fn(usize) + Sync),
    ) -> u64 {
        let stop = LaneStop {
            rank: &plan.rank,
            from: plan.rank[group[0] as usize],
        };
        let processed = self.lane_march(group, rows, Some(stop));
        progress(group.len());
        processed as u64
    }

    /// The all-pairs matrix of `plan` (entry (i, j) from the march of whichever of i, j ranks
    /// first) into `d` (n × n), in blocks of groups, asking `stop` between blocks. Each group is
    /// marched on its own: the same bits for any thread count and block size.
    fn lane_all_pairs_until(
        &self,
        plan: &SweepPlan,
        mut d: DistanceMatrix,
        progress: &(dyn Fn(usize) + Sync),
        stop: &dyn Fn() -> bool,
    ) -> Option<(DistanceMatrix, u64)> {
        let n = self.n;
        assert_eq!((d.rows(), d.cols()), (n, n));
        if n == 0 {
            return Some((d, 0));
        }
        let shared = SharedEntries(d.as_mut_slice().as_mut_ptr());
        let block = (rayon::current_num_threads() * 8).max(16);
        let mut processed = 0;
        for groups in plan.groups.chunks(block) {
            if stop() {
                return None;
            }
            let shared = &shared;
            processed += groups
                .par_iter()
                .map(|g| {
                    // SAFETY: each source's row is n entries of the n × n matrix, and the groups
                    // of a plan hold every vertex once, so no two marches write the same row.
                    let mut rows: Vec<&mut [f32]> = g
                        .iter()
                        .map(|&s| unsafe {
                            std::slice::from_raw_parts_mut(shared.0.add(s as usize * n), n)
                        })
                        .collect();
                    self.march_group(plan, g, &mut rows, progress)
                })
                .sum::<u64>();
        }
        mirror_by_rank(d.as_mut_slice(), n, &plan.rank);
        Some((d, processed))
    }

    /// The march, AVX2 build where the CPU has it.
    fn lane_march(
        &self,
        sources: &[u32],
        rows: &mut [&mut [f32]],
        stop: Option<LaneStop>,
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { self.lane_march_avx2(sources, rows, stop) };
        }
        self.lane_march_body(sources, rows, stop)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lane_march_avx2(
        &self,
        sources: &[u32],
        rows: &mut [&mut [f32]],
        stop: Option<LaneStop>,
    ) -> usize {
        self.lane_march_body(sources, rows, stop)
    }

    /// Marches from `sources` (lane l from `sources[l]`) until nothing is pending or `stop` is
    /// met, then writes lane l into `rows[l]`; returns the number of vertex processings.
    #[inline(always)]
    fn lane_march_body(
        &self,
        sources: &[u32],
        rows: &mut [&mut [f32]],
        stop: Option<LaneStop>,
    ) -> usize {
        let n = self.n;
        assert!(!sources.is_empty() && sources.len() <= LANES);
        assert_eq!(rows.len(), sources.len());
        // Lanes without a source stay at 0, so they never fall and never hold a vertex back.
        let mut unused = Lanes([0.0; LANES]);
        for l in 0..sources.len() {
            unused.0[l] = UNREACHED;
        }
        let mut t = vec![unused; n];
        // Lanes whose value fell since the vertex was last processed (all bits set).
        let mut pending = vec![Mask([0; LANES]); n];
        // The queue key of each vertex: its largest pending value (∞: not queued).
        let mut key = vec![f32::INFINITY; n];
        let mut heap = TrialHeap::default();
        for (l, &s) in sources.iter().enumerate() {
            let s = s as usize;
            t[s].0[l] = 0.0;
            pending[s].0[l] = u32::MAX;
            if key[s] != 0.0 {
                key[s] = 0.0;
                heap.push(0.0, s as u32);
            }
        }
        // The stop rule's state: required vertices not yet processed with every lane reached,
        // and the largest lane value of those that were.
        let (mut remaining, mut counted, mut most_final) = match stop {
            Some(s) => (n - s.from as usize, vec![false; n], 0.0f32),
            None => (usize::MAX, Vec::new(), 0.0),
        };
        let mut since_check = 0u32;
        let mut processed = 0;
        while let Some((k, v)) = heap.pop() {
            let v = v as usize;
            if key[v] != k {
                continue;
            }
            key[v] = f32::INFINITY;
            pending[v] = Mask([0; LANES]);
            processed += 1;
            if let Some(s) = stop {
                if s.rank[v] >= s.from {
                    let top = t[v].0.iter().fold(0.0f32, |a, &b| a.max(b));
                    if top < UNREACHED {
                        most_final = most_final.max(top);
                        if !std::mem::replace(&mut counted[v], true) {
                            remaining -= 1;
                        }
                    }
                }
                if remaining == 0 {
                    since_check += 1;
                    if since_check >= 32 || heap.peek_value().is_none_or(|k| k > most_final) {
                        since_check = 0;
                        if !pending_at_most(&heap, &key, &pending, &t, most_final) {
                            break;
                        }
                    }
                }
            }
            // The next vertex is likely the heap's top now: start loading its stencils.
            if let Some(u) = heap.peek_vertex() {
                self.prefetch_blocks(u as usize);
            }
            let blocks = &self.march_blocks
                [self.march_offsets[v] as usize..self.march_offsets[v + 1] as usize];
            for blk in blocks {
                // The derived geometry of the block's stencils, all at once (vectorised).
                let geometry: [CornerGeometry; MARCH_WIDTH] = std::array::from_fn(|s| {
                    CornerGeometry::from_frame(blk.g.edge[s], blk.g.along[s], blk.g.height[s])
                });
                for s in 0..MARCH_WIDTH {
                    let w = blk.w[s] as usize;
                    if w >= n {
                        break;
                    }
                    let g = geometry[s];
                    let ta = t[blk.a[s] as usize].0;
                    let tb = t[blk.b[s] as usize].0;
                    let mut q = [UNREACHED; LANES];
                    update_virtual_source_edge_lanes(&g, &ta, &tb, &mut q);
                    let tw = &mut t[w].0;
                    let old = *tw;
                    let fell: [u32; LANES] =
                        std::array::from_fn(|l| if q[l] < old[l] { u32::MAX } else { 0 });
                    if fell.iter().fold(0, |a, &b| a | b) != 0 {
                        for l in 0..LANES {
                            tw[l] = old[l].min(q[l]);
                        }
                        let p = &mut pending[w].0;
                        for l in 0..LANES {
                            p[l] |= fell[l];
                        }
                        // The largest pending value (values are ≥ 0: the others read as 0).
                        let most = (0..LANES)
                            .map(|l| f32::from_bits(tw[l].to_bits() & p[l]))
                            .fold(0.0f32, f32::max);
                        if most != key[w] {
                            key[w] = most;
                            heap.push(most, w as u32);
                        }
                    }
                }
            }
        }
        for (l, row) in rows.iter_mut().enumerate() {
            for (d, tv) in row.iter_mut().zip(&t) {
                let x = tv.0[l];
                *d = if x >= UNREACHED { f32::INFINITY } else { x };
            }
        }
        processed
    }
}

/// Whether μ of the stop rule, the smallest pending lane value of any queued vertex, is at most
/// `bound`: the scan ends at the first such value (the heap's array, smallest keys first, finds
/// one early when the march cannot stop yet).
fn pending_at_most(
    heap: &TrialHeap,
    key: &[f32],
    pending: &[Mask],
    t: &[Lanes],
    bound: f32,
) -> bool {
    heap.entries().any(|(k, v)| {
        let v = v as usize;
        key[v] == k && (0..LANES).any(|l| pending[v].0[l] != 0 && t[v].0[l] <= bound)
    })
}

/// Makes an n×n row-major matrix symmetric by copying each entry (i, j) whose row comes first in
/// the sweep (`rank[i] < rank[j]`) over its transpose; in tiles, so both sides stay in cache, and
/// in parallel over rows of tiles.
fn mirror_by_rank(data: &mut [f32], n: usize, rank: &[u32]) {
    const TILE: usize = 64;
    assert_eq!(data.len(), n * n);
    let shared = SharedEntries(data.as_mut_ptr());
    (0..n.div_ceil(TILE)).into_par_iter().for_each(|ti| {
        let shared = &shared;
        let bi = ti * TILE;
        for bj in (bi..n).step_by(TILE) {
            for i in bi..(bi + TILE).min(n) {
                let j0 = if bi == bj { i + 1 } else { bj };
                for j in j0..(bj + TILE).min(n) {
                    let (a, b) = (i * n + j, j * n + i);
                    // SAFETY: a, b < n² = data.len(). The task of tile row ti touches only the
                    // entries (i, j) and (j, i) with i in tile row ti and j ≥ i, so two tasks never
                    // touch the same entry: (j, i) of task ti would be (i', j') of task ti' only
                    // if j lies in tile row ti' and i ≥ j, i.e. i and j in one tile row, ti = ti'.
                    unsafe {
                        if rank[i] < rank[j] {
                            *shared.0.add(b) = *shared.0.add(a);
                        } else {
                            *shared.0.add(a) = *shared.0.add(b);
                        }
                    }
                }
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fim::FimOptions;
    use isoscope_mesh::{Topology, shapes};

    #[test]
    fn lanes_agree_with_single_source_marches() {
        let s = shapes::creature_with_vertices(2000, 0.5);
        let topo = Topology::build(&s.mesh);
        let fim = FimSolver::new(&s.mesh, &topo, FimOptions::default());
        let n = fim.vertex_count();
        let sources: Vec<u32> = fim.marching_order(&[700])[..8].to_vec();
        let mut lanes = vec![0.0f32; 8 * n];
        let processed = fim.march_lanes(&sources, &mut lanes);
        assert!(processed < n * 11 / 10, "{processed} processings of {n}");
        let mut single = vec![0.0f32; n];
        for (l, &src) in sources.iter().enumerate() {
            fim.solve_marching(src, &mut single);
            for v in 0..n {
                let (a, b) = (lanes[l * n + v], single[v]);
                assert!(
                    a <= b * (1.0 + 1e-5) + 1e-6,
                    "lane {l} vertex {v}: {a} > {b}"
                );
                assert!(a >= b * 0.99 - 1e-6, "lane {l} vertex {v}: {a} ≪ {b}");
            }
        }
    }

    #[test]
    fn symmetric_reuse_keeps_the_full_marches_entries() {
        let s = shapes::creature_with_vertices(900, 0.5);
        let topo = Topology::build(&s.mesh);
        let fim = FimSolver::new(&s.mesh, &topo, FimOptions::default());
        let n = fim.vertex_count();
        let plan = fim.sweep_plan();
        let mut all: Vec<u32> = plan.groups.iter().flatten().copied().collect();
        assert!(
            plan.groups
                .iter()
                .all(|g| !g.is_empty() && g.len() <= LANES)
        );
        all.sort_unstable();
        assert_eq!(
            all,
            (0..n as u32).collect::<Vec<_>>(),
            "every vertex in one group"
        );
        let zeros = || DistanceMatrix::zeros(n, n).unwrap();
        let (d, processed) = fim
            .lane_all_pairs_until(&plan, zeros(), &|_| {}, &|| false)
            .unwrap();
        assert!(processed < (n * n / 8) as u64, "{processed}");
        // Each group's full march, entry by entry, where the plan takes the entry from it.
        for g in &plan.groups {
            let mut rows = vec![0.0f32; g.len() * n];
            fim.march_lanes(g, &mut rows);
            for (l, &i) in g.iter().enumerate() {
                for j in 0..n {
                    if plan.rank[i as usize] <= plan.rank[j] {
                        assert_eq!(d.get(i as usize, j), rows[l * n + j], "entry ({i}, {j})");
                        assert_eq!(d.get(j, i as usize), rows[l * n + j], "entry ({j}, {i})");
                    }
                }
            }
        }
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (again, _) = pool
                .install(|| fim.lane_all_pairs_until(&plan, zeros(), &|_| {}, &|| false))
                .unwrap();
            assert!(again == d, "{threads} threads");
        }
    }

    #[test]
    fn all_pairs_keep_a_mirror_symmetry() {
        // The creature at rest is its own mirror image in x, vertex for vertex.
        let s = shapes::creature(32, 0.0);
        let topo = Topology::build(&s.mesh);
        let fim = FimSolver::new(&s.mesh, &topo, FimOptions::default());
        let p = &s.mesh.positions;
        let n = p.len();
        let mirror: Vec<usize> = (0..n)
            .map(|i| {
                let q = [-p[i][0], p[i][1], p[i][2]];
                let j = (0..n)
                    .min_by(|&a, &b| {
                        let d = |v: usize| (0..3).map(|k| (p[v][k] - q[k]).powi(2)).sum::<f64>();
                        d(a).total_cmp(&d(b))
                    })
                    .unwrap();
                assert!(
                    (0..3).all(|k| (p[j][k] - q[k]).abs() < 1e-9),
                    "vertex {i} has no twin"
                );
                j
            })
            .collect();
        let (d, _) = fim.marching_all_pairs(&|_| {}).unwrap();
        for i in 0..n {
            for j in 0..n {
                let (a, b) = (d.get(i, j), d.get(mirror[i], mirror[j]));
                assert!(
                    (a - b).abs() <= 1e-5 * a.max(b),
                    "({i}, {j}): {a} against {b}"
                );
            }
        }
    }
}
