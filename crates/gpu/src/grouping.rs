//! Which sources share a group of [`LANES`]: breadth-first searches over the stencil graph of
//! the mesh.
//!
//! The graph links every vertex to the vertices its stencils read (its neighbours, and the far
//! vertices of unfolded obtuse corners).

use std::collections::VecDeque;

use isoscope_geodesic::StencilTables;

use crate::fim::LANES;

/// The stencil graph as compressed rows: the vertices read by vertex v are
/// `targets[offsets[v]..offsets[v + 1]]`, each once.
pub(crate) struct StencilGraph {
    offsets: Vec<u32>,
    targets: Vec<u32>,
}

impl StencilGraph {
    /// The graph of `tables`' stencils.
    pub(crate) fn new(tables: &StencilTables) -> Self {
        let n = tables.tolerance.len();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut targets = Vec::new();
        offsets.push(0);
        for v in 0..n {
            let start = targets.len();
            let range = tables.stencil_offsets[v] as usize..tables.stencil_offsets[v + 1] as usize;
            for s in range {
                for x in tables.stencil_inputs[s] {
                    if x as usize != v && !targets[start..].contains(&x) {
                        targets.push(x);
                    }
                }
            }
            offsets.push(targets.len() as u32);
        }
        StencilGraph { offsets, targets }
    }

    /// Number of vertices.
    pub(crate) fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    fn around(&self, v: u32) -> &[u32] {
        &self.targets[self.offsets[v as usize] as usize..self.offsets[v as usize + 1] as usize]
    }

    /// The positions of `sources` reordered so that each run of [`LANES`] is close on the mesh:
    /// in `rank` order, the first source not yet placed and the next `LANES − 1` unplaced
    /// sources a breadth-first search from it meets; where its component holds fewer, the group
    /// is filled from the next seed's search. Nearby sources converge in fewer sweeps together.
    pub(crate) fn group_order(&self, sources: &[u32], rank: &[u32]) -> Vec<usize> {
        let n = self.len();
        let mut by_rank: Vec<usize> = (0..sources.len()).collect();
        by_rank.sort_by_key(|&i| (rank[sources[i] as usize], i));
        // The unplaced positions of each vertex (a source may be asked for twice).
        let mut waiting: Vec<Vec<usize>> = vec![Vec::new(); n];
        for &i in by_rank.iter().rev() {
            waiting[sources[i] as usize].push(i);
        }
        let mut placed = vec![false; sources.len()];
        let mut out = Vec::with_capacity(sources.len());
        let mut stamp = vec![u32::MAX; n];
        let mut queue = VecDeque::new();
        for (round, &seed) in by_rank.iter().enumerate() {
            if placed[seed] {
                continue;
            }
            // A group left short by a search that ran out of reachable sources is filled on.
            let start = out.len() / LANES * LANES;
            queue.clear();
            queue.push_back(sources[seed]);
            stamp[sources[seed] as usize] = round as u32;
            'search: while let Some(u) = queue.pop_front() {
                while let Some(i) = waiting[u as usize].pop() {
                    placed[i] = true;
                    out.push(i);
                    if out.len() - start == LANES {
                        break 'search;
                    }
                }
                for &w in self.around(u) {
                    if stamp[w as usize] != round as u32 {
                        stamp[w as usize] = round as u32;
                        queue.push_back(w);
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_geodesic::{FimOptions, FimSolver};
    use isoscope_mesh::{Topology, shapes};

    fn graph() -> (StencilGraph, Vec<u32>) {
        let shape = shapes::creature_with_vertices(600, 0.5);
        let topo = Topology::build(&shape.mesh);
        let solver = FimSolver::new(&shape.mesh, &topo, FimOptions::default());
        let n = solver.vertex_count();
        let all: Vec<u32> = (0..n as u32).collect();
        let mut rank = vec![0u32; n];
        for (r, i) in solver.locality_order(&all).into_iter().enumerate() {
            rank[i] = r as u32;
        }
        (StencilGraph::new(&solver.tables()), rank)
    }

    #[test]
    fn group_order_is_a_permutation_and_keeps_duplicates() {
        let (g, rank) = graph();
        let mut sources: Vec<u32> = (0..g.len() as u32).step_by(3).collect();
        sources.push(5);
        sources.push(5);
        let mut order = g.group_order(&sources, &rank);
        order.sort_unstable();
        assert_eq!(order, (0..sources.len()).collect::<Vec<_>>());
    }
}
