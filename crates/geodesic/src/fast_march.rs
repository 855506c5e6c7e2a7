//! The FIM's stencils and local solver in fast-marching order (Kimmel & Sethian 1998): one source
//! at a time, vertices accepted in increasing order of value from a trial heap, so every stencil
//! is evaluated from final inputs and no convergence test is needed. Single rows (a click in the
//! viewer, farthest-point sampling, landmark rows) march here; all pairs march [`crate::LANES`]
//! sources at a time ([`crate::lane_march`]) in the sweep order chosen here
//! ([`FimSolver::sweep_ranks`]).

use rayon::prelude::*;

use crate::fim::{FimSolver, MARCH_WIDTH};
use crate::local_solver::{UNREACHED, update_virtual_source_edge_soa};
use crate::trial_heap::TrialHeap;

/// Sources per candidate order when [`FimSolver::sweep_ranks`] prices the orders.
pub const SWEEP_SAMPLES: usize = 16;

/// Which vertices a march must accept before it may stop.
#[derive(Clone, Copy)]
struct StopRule<'a> {
    /// Sweep rank of every vertex.
    rank: &'a [u32],
    /// The march may stop once every vertex of rank above this one is accepted.
    above: u32,
}

impl FimSolver {
    /// Distances from one source by accepting vertices in increasing order of value (the fast
    /// marching order of Kimmel & Sethian) with the same stencils (obtuse corners unfolded) and
    /// local solver as FIM: each stencil is evaluated when one of its inputs is accepted, so every
    /// value comes from final inputs. One pass, no convergence test; one source at a time.
    pub fn solve_marching(&self, source: u32, out: &mut [f32]) {
        self.march(&[source], out, None, None);
    }

    /// Every vertex in the order a march from all of `sources` at once accepts it (by increasing
    /// distance from the nearest source), then the vertices it does not reach in increasing index.
    /// An ordering that follows the fronts from those sources: the GPU sweep kernel sweeps a
    /// group of nearby sources in it.
    pub fn marching_order(&self, sources: &[u32]) -> Vec<u32> {
        let mut order = Vec::with_capacity(self.n);
        let mut out = vec![0.0; self.n];
        self.march(sources, &mut out, None, Some(&mut order));
        order.extend((0..self.n as u32).filter(|&v| !out[v as usize].is_finite()));
        order
    }

    /// The march, AVX2 build where the CPU has it; returns the number of vertices accepted.
    fn march(
        &self,
        sources: &[u32],
        out: &mut [f32],
        stop: Option<StopRule>,
        visited: Option<&mut Vec<u32>>,
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.march_avx2(sources, out, stop, visited) };
        }
        self.march_body(sources, out, stop, visited)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn march_avx2(
        &self,
        sources: &[u32],
        out: &mut [f32],
        stop: Option<StopRule>,
        visited: Option<&mut Vec<u32>>,
    ) -> usize {
        self.march_body(sources, out, stop, visited)
    }

    /// Marches from `sources` (each at 0) into `out` (every vertex: final values where accepted,
    /// trial or +inf elsewhere); with a stop rule, stops once the vertices it names are accepted;
    /// `visited` receives the vertices in the order they are accepted.
    #[inline(always)]
    fn march_body(
        &self,
        sources: &[u32],
        out: &mut [f32],
        stop: Option<StopRule>,
        mut visited: Option<&mut Vec<u32>>,
    ) -> usize {
        let n = self.n;
        // An accepted vertex holds its value negated (its sign bit is the "done" flag), so a
        // comparison `q < t[w]` with q ≥ 0 also says that w is not accepted yet. Slot n is the
        // sentinel of unused block lanes: no update goes below its value.
        let mut t = vec![UNREACHED; n + 1];
        t[n] = f32::NEG_INFINITY;
        let mut heap = TrialHeap::default();
        let mut remaining = match stop {
            Some(s) => (n as u32 - 1 - s.above) as usize,
            None => usize::MAX,
        };
        let mut accepted = 0;
        for &source in sources {
            t[source as usize] = 0.0;
            if remaining > 0 {
                heap.push(0.0, source);
            }
        }
        while let Some((_, v)) = heap.pop() {
            let v = v as usize;
            // A vertex pushed again after its value fell leaves stale entries behind.
            if t[v].is_sign_negative() {
                continue;
            }
            t[v] = -t[v];
            accepted += 1;
            if let Some(order) = visited.as_deref_mut() {
                order.push(v as u32);
            }
            if let Some(s) = stop
                && s.rank[v] > s.above
            {
                remaining -= 1;
                if remaining == 0 {
                    break;
                }
            }
            // The next vertex is likely the heap's top now: start loading its stencils.
            if let Some(u) = heap.peek_vertex() {
                self.prefetch_blocks(u as usize);
            }
            // Every stencil reading v, MARCH_WIDTH at a time.
            let blocks = &self.march_blocks
                [self.march_offsets[v] as usize..self.march_offsets[v + 1] as usize];
            for blk in blocks {
                // SAFETY (the three gathers): every index in a block is a vertex (< n) or the
                // sentinel n, and `t` has n + 1 slots ([`FimSolver::new`] builds them so).
                let at = |i: u32| unsafe { *t.get_unchecked(i as usize) };
                let t1: [f32; MARCH_WIDTH] = std::array::from_fn(|k| at(blk.a[k]).abs());
                let t2: [f32; MARCH_WIDTH] = std::array::from_fn(|k| at(blk.b[k]).abs());
                let tw: [f32; MARCH_WIDTH] = std::array::from_fn(|k| at(blk.w[k]));
                let mut q = [UNREACHED; MARCH_WIDTH];
                update_virtual_source_edge_soa(&blk.g, &t1, &t2, &mut q);
                // The lanes that improve (never an accepted vertex), without a branch per lane.
                let mut better = 0u32;
                for k in 0..MARCH_WIDTH {
                    better |= ((q[k] < tw[k]) as u32) << k;
                }
                while better != 0 {
                    let k = better.trailing_zeros() as usize;
                    better &= better - 1;
                    let w = blk.w[k];
                    // Two lanes of a block may update the same vertex: compare again.
                    if q[k] < t[w as usize] {
                        t[w as usize] = q[k];
                        heap.push(q[k], w);
                    }
                }
            }
        }
        for (d, &v) in out.iter_mut().zip(&t) {
            let v = v.abs();
            *d = if v >= UNREACHED { f32::INFINITY } else { v };
        }
        accepted
    }

    /// Asks the CPU to bring the first stencil block of vertex `u` into cache.
    #[inline(always)]
    pub(crate) fn prefetch_blocks(&self, u: usize) {
        #[cfg(target_arch = "x86_64")]
        if let Some(blk) = self.march_blocks.get(self.march_offsets[u] as usize) {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let p = (blk as *const crate::fim::MarchBlock).cast::<i8>();
            for line in 0..std::mem::size_of::<crate::fim::MarchBlock>().div_ceil(64) {
                // SAFETY: a prefetch never faults; the addresses lie inside the block anyway.
                unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(line * 64)) };
            }
        }
    }

    /// [`FimSolver::solve_marching`] from each source, in parallel over sources (`sources.len() × n`,
    /// row-major); `progress` is called with the number of rows finished.
    pub fn marching_rows_into(
        &self,
        sources: &[u32],
        out: &mut [f32],
        progress: &(dyn Fn(usize) + Sync),
    ) {
        let n = self.n;
        assert_eq!(out.len(), sources.len() * n);
        out.par_chunks_mut(n.max(1))
            .zip(sources.par_iter())
            .for_each(|(row, &s)| {
                self.solve_marching(s, row);
                progress(1);
            });
    }

    /// The sweep order that [`FimSolver::sweep_plan`] groups, as every vertex's rank. Candidates,
    /// per connected component (components one after another, by lowest vertex): increasing and
    /// decreasing distance from an extreme vertex A (farthest from the component's lowest vertex),
    /// the same from B (farthest from A), and decreasing distance from a centre C (least
    /// max(d_A, d_B)). Each is priced by the vertices its stopped marches accept from
    /// `SWEEP_SAMPLES` sources at evenly spaced ranks; the cheapest wins (ties: the first).
    pub fn sweep_ranks(&self) -> Vec<u32> {
        let n = self.n;
        if n == 0 {
            return Vec::new();
        }
        let fields = self.extreme_fields();
        let keys: [fn(&[f32; 3]) -> f32; 5] = [|f| f[0], |f| -f[0], |f| f[1], |f| -f[1], |f| -f[2]];
        let priced: Vec<(u64, Vec<u32>)> = keys
            .par_iter()
            .map(|key| {
                let mut order: Vec<u32> = (0..n as u32).collect();
                order.sort_by(|&a, &b| {
                    let (fa, fb) = (&fields[a as usize], &fields[b as usize]);
                    fa.0.cmp(&fb.0)
                        .then(key(&fa.1).total_cmp(&key(&fb.1)))
                        .then(a.cmp(&b))
                });
                let mut rank = vec![0u32; n];
                for (r, &v) in order.iter().enumerate() {
                    rank[v as usize] = r as u32;
                }
                let mut field = vec![0.0f32; n];
                let samples = SWEEP_SAMPLES.min(n);
                let cost: u64 = (0..samples)
                    .map(|k| {
                        let r = (2 * k + 1) * n / (2 * samples);
                        let stop = StopRule {
                            rank: &rank,
                            above: r as u32,
                        };
                        self.march(&[order[r]], &mut field, Some(stop), None) as u64
                    })
                    .sum();
                tracing::debug!(cost, "sweep order candidate");
                (cost, rank)
            })
            .collect();
        // The cheapest; among equals the first (`min_by_key` keeps the first minimum).
        priced
            .into_iter()
            .min_by_key(|(cost, _)| *cost)
            .map(|(_, rank)| rank)
            .unwrap_or_default()
    }

    /// Per vertex: its component (numbered by lowest vertex) and its distances from the
    /// component's extreme vertices A and B and from its centre C (see [`FimSolver::sweep_ranks`]).
    fn extreme_fields(&self) -> Vec<(u32, [f32; 3])> {
        let n = self.n;
        let mut fields = vec![(u32::MAX, [0.0f32; 3]); n];
        let mut f = vec![vec![0.0f32; n]; 3];
        let farthest = |field: &[f32], from: usize| {
            (0..n)
                .filter(|&v| field[v].is_finite())
                .max_by(|&a, &b| field[a].total_cmp(&field[b]).then(b.cmp(&a)))
                .unwrap_or(from)
        };
        let mut component = 0u32;
        for seed in 0..n {
            if fields[seed].0 != u32::MAX {
                continue;
            }
            self.solve_marching(seed as u32, &mut f[2]);
            let a = farthest(&f[2], seed);
            self.solve_marching(a as u32, &mut f[0]);
            let b = farthest(&f[0], a);
            self.solve_marching(b as u32, &mut f[1]);
            let c = (0..n)
                .filter(|&v| f[0][v].is_finite())
                .min_by(|&x, &y| {
                    f[0][x]
                        .max(f[1][x])
                        .total_cmp(&f[0][y].max(f[1][y]))
                        .then(x.cmp(&y))
                })
                .unwrap_or(seed);
            self.solve_marching(c as u32, &mut f[2]);
            for v in 0..n {
                if f[0][v].is_finite() {
                    fields[v] = (component, [f[0][v], f[1][v], f[2][v]]);
                }
            }
            component += 1;
        }
        fields
    }
}
