// Scratch: sweeps with key windows (dirty region as intervals of distance from each reference).
use isoscope_geodesic::local_solver::CornerGeometry;
use isoscope_geodesic::{FimOptions, FimSolver};
use isoscope_mesh::{Topology, shapes};

fn upd(g: &CornerGeometry, t1: f32, t2: f32) -> f32 {
    let by_edge = (t1 + g.d1).min(t2 + g.d2);
    if t1 >= 1e30 || t2 >= 1e30 { return by_edge; }
    let sx = 0.5 * ((t2 - t1) * (t2 + t1) * g.inv_edge + g.edge);
    let sy2 = (t2 - sx) * (t2 + sx);
    let sy = -(sy2.max(0.0)).sqrt();
    let dy = g.height - sy;
    let dx = g.along - sx;
    let cn = sx * dy - dx * sy;
    let p = (dx * dx + dy * dy).sqrt();
    if sy2 > 0.0 && cn >= 0.0 && cn <= g.edge * dy { p.min(by_edge) } else { by_edge }
}

fn main() {
    let target: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(5000);
    let mode: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(0);
    let shape = shapes::creature_with_vertices(target, 0.5);
    let mesh = &shape.mesh;
    let topo = Topology::build(mesh);
    let n = mesh.vertex_count();
    let solver = FimSolver::new(mesh, &topo, FimOptions::default());
    let t = solver.tables();
    let geo: Vec<CornerGeometry> = t.stencil_frames.iter().map(|f| CornerGeometry::from_frame(f[0], f[1], f[2])).collect();
    // refs by fps
    let (first, _) = solver.solve_rows(&[0]);
    let far = |d: &[f32]| (0..n).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap() as u32;
    let mut nearest = vec![f32::INFINITY; n];
    let mut r = far(&first);
    let mut keys: Vec<Vec<f32>> = Vec::new();
    for _ in 0..4 { let (row, _) = solver.solve_rows(&[r]); for (m, d) in nearest.iter_mut().zip(&row) { *m = m.min(*d); } keys.push(row); r = far(&nearest); }
    let mut lists = Vec::new();
    for k in &keys { let mut o: Vec<u32> = (0..n as u32).collect(); o.sort_by(|&a, &b| k[a as usize].total_cmp(&k[b as usize])); let mut b = o.clone(); b.reverse(); lists.push(o); lists.push(b); }
    // h: max over stencils of |key(v) - key(input)|
    let mut h = 0f32;
    for v in 0..n { for s in t.stencil_offsets[v] as usize..t.stencil_offsets[v+1] as usize { for &x in &t.stencil_inputs[s] { for k in &keys { h = h.max((k[v] - k[x as usize]).abs()); } } } }
    let all: Vec<u32> = (0..n as u32).collect();
    let loc = solver.locality_order(&all);
    let groups: Vec<Vec<u32>> = loc.chunks(8).map(|c| c.iter().map(|&i| i as u32).collect()).collect();
    let tolf: f32 = std::env::var("TOLF").map(|x| x.parse().unwrap()).unwrap_or(1.0);
    let pick: Vec<usize> = (0..groups.len()).step_by((groups.len() / 40).max(1)).collect();
    let (mut tot_sw, mut tot_eval, mut tot_scan, mut maxerr) = (0usize, 0usize, 0usize, 0f32);
    for &gi in &pick {
        let srcs = &groups[gi];
        let mut d = vec![[1e30f32; 8]; n];
        let mut win = [[f32::INFINITY, f32::NEG_INFINITY]; 4];
        for (l, &s) in srcs.iter().enumerate() { d[s as usize][l] = 0.0; for r in 0..4 { let k = keys[r][s as usize]; win[r][0] = win[r][0].min(k - h); win[r][1] = win[r][1].max(k + h); } }
        let mut sweeps = 0;
        loop {
            let li = sweeps % 8; let r = li / 2;
            let o = &lists[li];
            let mut next = [[f32::INFINITY, f32::NEG_INFINITY]; 4];
            let mut changed = false;
            for &v in o {
                let v = v as usize;
                tot_scan += 1;
                let inside = |w: &[[f32; 2]; 4], rr: usize| keys[rr][v] >= w[rr][0] && keys[rr][v] <= w[rr][1];
                let ok = if mode == 0 { true } else if mode == 1 { inside(&win, r) } else { (0..4).all(|rr| inside(&win, rr)) };
                if !ok { continue; }
                tot_eval += 1;
                let mut best = d[v];
                for k in t.stencil_offsets[v] as usize..t.stencil_offsets[v+1] as usize {
                    let [a, b] = t.stencil_inputs[k];
                    for l in 0..8 { let u = upd(&geo[k], d[a as usize][l], d[b as usize][l]); if u < best[l] { best[l] = u; } }
                }
                let mut ch = false;
                for l in 0..8 { if best[l] < d[v][l] { if d[v][l] - best[l] > tolf * t.tolerance[v] { ch = true; } d[v][l] = best[l]; } }
                if ch {
                    changed = true;
                    for rr in 0..4 { let k = keys[rr][v]; for w in [&mut win, &mut next] { w[rr][0] = w[rr][0].min(k - h); w[rr][1] = w[rr][1].max(k + h); } }
                }
            }
            win = next;
            sweeps += 1;
            if !changed { break; }
        }
        tot_sw += sweeps;
        let fin = solver.solve_rows(srcs).0;
        for l in 0..8 { for v in 0..n { maxerr = maxerr.max((d[v][l] - fin[l*n+v]).abs()); } }
    }
    let g = pick.len() as f64;
    println!("tolf {tolf} n {n} mode {mode} h {h} sweeps {:.1} evals/n {:.1} scans/n {:.1} maxerr {maxerr}", tot_sw as f64 / g, tot_eval as f64 / g / n as f64, tot_scan as f64 / g / n as f64);
}
