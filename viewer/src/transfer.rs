//! Colourings for looking at maps: a smooth colouring of X (its normalised coordinates as RGB)
//! and its transfer to Y through a map X → Y (mean colour of each vertex's preimages; vertices
//! no vertex maps to take the colour of the nearest one that has it, by breadth-first search).

use std::collections::VecDeque;

use isoscope_mesh::{Topology, TriMesh};

/// RGB from the position, each axis scaled to [0, 1] over the bounding box.
pub fn coordinate_colors(mesh: &TriMesh) -> Vec<[u8; 3]> {
    let b = mesh.bbox();
    mesh.positions
        .iter()
        .map(|p| {
            std::array::from_fn(|c| {
                let span = (b.max[c] - b.min[c]).max(1e-12);
                (((p[c] - b.min[c]) / span) * 215.0 + 30.0) as u8
            })
        })
        .collect()
}

/// Colours of Y given colours of X and `map[p]` (vertex of Y for each vertex p of X).
pub fn transfer_colors(
    x_colors: &[[u8; 3]],
    map: &[u32],
    y_topology: &Topology,
    ny: usize,
) -> Vec<[u8; 3]> {
    let mut sum = vec![[0u32; 3]; ny];
    let mut count = vec![0u32; ny];
    for (p, &q) in map.iter().enumerate() {
        let q = q as usize;
        for c in 0..3 {
            sum[q][c] += x_colors[p][c] as u32;
        }
        count[q] += 1;
    }
    let mut out: Vec<Option<[u8; 3]>> = (0..ny)
        .map(|q| (count[q] > 0).then(|| std::array::from_fn(|c| (sum[q][c] / count[q]) as u8)))
        .collect();
    let mut queue: VecDeque<usize> = (0..ny).filter(|&q| out[q].is_some()).collect();
    while let Some(q) = queue.pop_front() {
        let c = out[q];
        for &r in y_topology.vertex_vertices.row(q) {
            let r = r as usize;
            if out[r].is_none() {
                out[r] = c;
                queue.push_back(r);
            }
        }
    }
    out.into_iter()
        .map(|c| c.unwrap_or([128, 128, 128]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_transfers_unchanged_and_holes_fill_from_neighbours() {
        let s = isoscope_mesh::shapes::build("plane", 6, 0.0).unwrap();
        let topo = Topology::build(&s.mesh);
        let n = s.mesh.vertex_count();
        let cx = coordinate_colors(&s.mesh);
        let id: Vec<u32> = (0..n as u32).collect();
        assert_eq!(transfer_colors(&cx, &id, &topo, n), cx);
        // Everything onto vertex 0: every vertex of Y gets vertex 0's mean colour.
        let all0 = vec![0u32; n];
        let t = transfer_colors(&cx, &all0, &topo, n);
        assert!(t.iter().all(|c| *c == t[0]));
    }
}
