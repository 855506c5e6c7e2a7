//! Neighbourhoods along a mesh's edges, for full-resolution work where no distance matrix is
//! held: each vertex's nearest vertices by edge-path length (the candidate images of the lift,
//! [`crate::lift`]), and each vertex's nearest seed (which vertex of a decimation stands for it).
//!
//! Edge paths overestimate geodesics by a few per cent, which does not matter here: both only
//! choose *which* vertices are near, never how far they are.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use isoscope_mesh::{Topology, TriMesh, trimesh::norm, trimesh::sub};
use rayon::prelude::*;

/// A heap key: a non-negative length ordered as its bits are (positive floats order so).
fn key(length: f64) -> u64 {
    length.to_bits()
}

/// For every vertex, its `count` nearest vertices by edge-path length, itself first, ascending
/// (ties by discovery): row-major n × count. A component with fewer vertices repeats its last.
pub fn nearest_vertices(mesh: &TriMesh, topology: &Topology, count: usize) -> Vec<u32> {
    let n = mesh.vertex_count();
    let count = count.max(1);
    let mut out = vec![0u32; n * count];
    out.par_chunks_mut(count).enumerate().for_each_init(
        || (vec![f64::INFINITY; n], Vec::<u32>::new(), BinaryHeap::new()),
        |(dist, touched, heap), (v, row)| {
            let mut found = 0;
            dist[v] = 0.0;
            touched.push(v as u32);
            heap.push(Reverse((key(0.0), v as u32)));
            while let Some(Reverse((k, u))) = heap.pop() {
                let du = f64::from_bits(k);
                if du > dist[u as usize] {
                    continue;
                }
                row[found] = u;
                found += 1;
                if found == count {
                    break;
                }
                // Settled: mark it so that it is not emitted twice.
                dist[u as usize] = -1.0;
                let pu = mesh.positions[u as usize];
                for &w in topology.vertex_vertices.row(u as usize) {
                    let dw = dist[w as usize];
                    if dw < 0.0 {
                        continue;
                    }
                    let nd = du + norm(sub(mesh.positions[w as usize], pu));
                    if nd < dw {
                        if dw == f64::INFINITY {
                            touched.push(w);
                        }
                        dist[w as usize] = nd;
                        heap.push(Reverse((key(nd), w)));
                    }
                }
            }
            let last = row[found.max(1) - 1];
            row[found.max(1)..].iter_mut().for_each(|r| *r = last);
            for &t in touched.iter() {
                dist[t as usize] = f64::INFINITY;
            }
            touched.clear();
            heap.clear();
        },
    );
    out
}

/// For every vertex, the index (into `seeds`) of the seed nearest it by edge-path length: one
/// Dijkstra from all seeds at once. A vertex no seed reaches (another component) gets the seed
/// nearest it in space.
pub fn nearest_seed(mesh: &TriMesh, topology: &Topology, seeds: &[u32]) -> Vec<u32> {
    let n = mesh.vertex_count();
    let mut dist = vec![f64::INFINITY; n];
    let mut label = vec![u32::MAX; n];
    let mut heap = BinaryHeap::new();
    for (i, &s) in seeds.iter().enumerate() {
        dist[s as usize] = 0.0;
        label[s as usize] = i as u32;
        heap.push(Reverse((key(0.0), s)));
    }
    while let Some(Reverse((k, u))) = heap.pop() {
        let du = f64::from_bits(k);
        if du > dist[u as usize] {
            continue;
        }
        let pu = mesh.positions[u as usize];
        for &w in topology.vertex_vertices.row(u as usize) {
            let nd = du + norm(sub(mesh.positions[w as usize], pu));
            if nd < dist[w as usize] {
                dist[w as usize] = nd;
                label[w as usize] = label[u as usize];
                heap.push(Reverse((key(nd), w)));
            }
        }
    }
    if !seeds.is_empty() {
        for v in 0..n {
            if label[v] == u32::MAX {
                let p = mesh.positions[v];
                let (i, _) = seeds
                    .iter()
                    .enumerate()
                    .map(|(i, &s)| (i, norm(sub(mesh.positions[s as usize], p))))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("seeds");
                label[v] = i as u32;
            }
        }
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;
    use isoscope_mesh::shapes::plane;

    #[test]
    fn the_nearest_vertices_of_a_grid_vertex_are_its_rings_in_order() {
        let mesh = plane(1.0, 10).mesh;
        let topo = Topology::build(&mesh);
        let near = nearest_vertices(&mesh, &topo, 5);
        let centre = 5 * 11 + 5;
        let row = &near[centre * 5..centre * 5 + 5];
        assert_eq!(row[0] as usize, centre);
        let mut ring: Vec<usize> = row[1..].iter().map(|&v| v as usize).collect();
        ring.sort_unstable();
        // The four axis neighbours (length 0.1) come before any diagonal (0.1·√2).
        assert_eq!(ring, [centre - 11, centre - 1, centre + 1, centre + 11]);
    }

    #[test]
    fn every_vertex_gets_its_nearest_seed() {
        let mesh = plane(1.0, 10).mesh;
        let topo = Topology::build(&mesh);
        // Seeds at two corners of the first row: each half of the row goes to its own corner.
        let label = nearest_seed(&mesh, &topo, &[0, 10]);
        assert_eq!(label[1], 0);
        assert_eq!(label[4], 0);
        assert_eq!(label[6], 1);
        assert_eq!(label[9], 1);
        assert_eq!(label[11 + 9], 1);
    }
}
