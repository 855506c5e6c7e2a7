//! Geodesic farthest-point sampling: each new sample is the vertex farthest, in geodesic distance
//! (a fast march on the FIM's stencils), from all samples so far (landmarks for Nyström, sources
//! for benchmarks).

use crate::fim::FimSolver;

/// `k` vertices by geodesic farthest-point sampling from `start`; deterministic. Vertices in other
/// components than `start` are never picked (their distance is infinite): fewer than `k` may come
/// back only when the component has fewer vertices.
pub fn geodesic_fps(solver: &FimSolver, k: usize, start: u32) -> Vec<u32> {
    sample(solver, k, start, |_| {})
}

/// [`geodesic_fps`] with the distance rows it computed on the way (`picked.len() × n`, row-major:
/// row a holds the distances from vertex `picked[a]`, by fast marching): the landmark rows of a
/// Nyström extension without solving them a second time. `progress` is called once per pick.
pub fn geodesic_fps_rows(
    solver: &FimSolver,
    k: usize,
    start: u32,
    progress: &dyn Fn(usize),
) -> (Vec<u32>, Vec<f32>) {
    let mut rows = Vec::with_capacity(k.min(solver.vertex_count()) * solver.vertex_count());
    let picked = sample(solver, k, start, |field| {
        rows.extend_from_slice(field);
        progress(1);
    });
    (picked, rows)
}

/// Farthest-point sampling by one fast march per pick (a single-source march is several times
/// faster than a one-lane FIM solve); `row` sees each pick's distance field in order.
fn sample(solver: &FimSolver, k: usize, start: u32, mut row: impl FnMut(&[f32])) -> Vec<u32> {
    let n = solver.vertex_count();
    if n == 0 || k == 0 {
        return Vec::new();
    }
    let mut min_dist = vec![f32::INFINITY; n];
    let mut picked = Vec::with_capacity(k.min(n));
    let mut field = vec![0.0f32; n];
    let mut cur = (start as usize).min(n - 1) as u32;
    while picked.len() < k.min(n) {
        picked.push(cur);
        solver.solve_marching(cur, &mut field);
        row(&field);
        for (m, &d) in min_dist.iter_mut().zip(&field) {
            if d < *m {
                *m = d;
            }
        }
        // The farthest finite vertex; ties to the lowest index.
        let mut best = (-1.0f32, None);
        for (v, &d) in min_dist.iter().enumerate() {
            if d.is_finite() && d > best.0 {
                best = (d, Some(v as u32));
            }
        }
        match best.1 {
            Some(v) if best.0 > 0.0 => cur = v,
            _ => break,
        }
    }
    picked
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fim::FimOptions;
    use isoscope_mesh::{Topology, shapes};

    #[test]
    fn second_sample_is_the_antipode() {
        let s = shapes::icosphere(1.0, 8);
        let topo = Topology::build(&s.mesh);
        let fim = FimSolver::new(&s.mesh, &topo, FimOptions::default());
        let p = geodesic_fps(&fim, 6, 0);
        assert_eq!(p.len(), 6);
        let a = s.mesh.positions[p[0] as usize];
        let b = s.mesh.positions[p[1] as usize];
        assert!(
            (a[0] + b[0]).abs() < 1e-9 && (a[1] + b[1]).abs() < 1e-9 && (a[2] + b[2]).abs() < 1e-9
        );
        let mut q = p.clone();
        q.sort_unstable();
        q.dedup();
        assert_eq!(q.len(), 6);
    }

    #[test]
    fn rows_are_the_picks_distance_fields() {
        let s = shapes::icosphere(1.0, 6);
        let topo = Topology::build(&s.mesh);
        let fim = FimSolver::new(&s.mesh, &topo, FimOptions::default());
        let n = s.mesh.vertex_count();
        let (p, rows) = geodesic_fps_rows(&fim, 5, 3, &|_| {});
        assert_eq!(p, geodesic_fps(&fim, 5, 3));
        assert_eq!(rows.len(), 5 * n);
        let mut field = vec![0.0f32; n];
        for (a, &v) in p.iter().enumerate() {
            fim.solve_marching(v, &mut field);
            assert_eq!(&rows[a * n..(a + 1) * n], &field[..]);
            assert_eq!(rows[a * n + v as usize], 0.0);
        }
    }
}
