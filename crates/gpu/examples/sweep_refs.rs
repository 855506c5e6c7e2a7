// Scratch: sweeps needed per 8-source group when the first sweep follows the distance order from
// the nearest of R reference vertices, then the standard orderings.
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

fn fps(solver: &FimSolver, n: usize, k: usize) -> (Vec<u32>, Vec<Vec<f32>>) {
    let (first, _) = solver.solve_rows(&[0]);
    let mut nearest = vec![f32::INFINITY; n];
    let far = |d: &[f32]| (0..n).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap() as u32;
    let mut r = far(&first);
    let (mut refs, mut rows) = (Vec::new(), Vec::new());
    for _ in 0..k {
        let (row, _) = solver.solve_rows(&[r]);
        for (m, d) in nearest.iter_mut().zip(&row) { *m = m.min(*d); }
        refs.push(r); rows.push(row);
        r = far(&nearest);
    }
    (refs, rows)
}

fn order_by(row: &[f32]) -> Vec<u32> {
    let mut o: Vec<u32> = (0..row.len() as u32).collect();
    o.sort_by(|&a, &b| row[a as usize].total_cmp(&row[b as usize]).then(a.cmp(&b)));
    o
}

fn main() {
    let target: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(5000);
    let nrefs: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(16);
    let mode: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(0);
    let shape = shapes::creature_with_vertices(target, 0.5);
    let mesh = &shape.mesh;
    let topo = Topology::build(mesh);
    let n = mesh.vertex_count();
    let solver = FimSolver::new(mesh, &topo, FimOptions::default());
    let t = solver.tables();
    let geo: Vec<CornerGeometry> = t.stencil_frames.iter().map(|f| CornerGeometry::from_frame(f[0], f[1], f[2])).collect();
    let (_, std_rows) = fps(&solver, n, 4);
    let mut standard = Vec::new();
    for r in &std_rows { let o = order_by(r); let mut b = o.clone(); b.reverse(); standard.push(o); standard.push(b); }
    let (refs, ref_rows) = fps(&solver, n, nrefs.max(1));
    let ref_orders: Vec<Vec<u32>> = ref_rows.iter().map(|r| order_by(r)).collect();
    let all: Vec<u32> = (0..n as u32).collect();
    let loc = solver.locality_order(&all);
    let mut groups: Vec<Vec<u32>> = loc.chunks(8).map(|c| c.iter().map(|&i| i as u32).collect()).collect();
    if std::env::var("TIGHT").is_ok() {
        let mut taken = vec![false; n];
        groups.clear();
        for &u0 in &loc {
            if taken[u0] { continue; }
            let mut g = Vec::new();
            let mut dist = vec![f32::INFINITY; n];
            let mut heap = std::collections::BinaryHeap::new();
            dist[u0] = 0.0; heap.push((std::cmp::Reverse(0u32), u0 as u32));
            while let Some((std::cmp::Reverse(db), u)) = heap.pop() {
                let du = f32::from_bits(db);
                if du > dist[u as usize] { continue; }
                if !taken[u as usize] { taken[u as usize] = true; g.push(u); if g.len() == 8 { break; } }
                for k in t.stencil_offsets[u as usize] as usize..t.stencil_offsets[u as usize + 1] as usize {
                    for (j, &w) in t.stencil_inputs[k].iter().enumerate() {
                        let len = if j == 0 { geo[k].d1 } else { geo[k].d2 };
                        let nd = du + len;
                        if nd < dist[w as usize] { dist[w as usize] = nd; heap.push((std::cmp::Reverse(nd.to_bits()), w)); }
                    }
                }
            }
            groups.push(g);
        }
    }
    let pick: Vec<usize> = (0..groups.len()).step_by((groups.len() / 40).max(1)).collect();
    let mut tot = 0usize; let mut mx = 0;
    for &gi in &pick {
        let srcs = &groups[gi];
        // nearest reference to the group's first source
        let s0 = srcs[0] as usize;
        let best_ref = (0..refs.len()).min_by(|&a, &b| ref_rows[a][s0].total_cmp(&ref_rows[b][s0])).unwrap();
        let mut seq: Vec<&Vec<u32>> = Vec::new();
        if nrefs > 0 && mode < 3 { seq.push(&ref_orders[best_ref]); if mode == 1 { seq.push(&ref_orders[best_ref]); } }
        let mut d = vec![[1e30f32; 8]; n];
        for (l, &s) in srcs.iter().enumerate() { d[s as usize][l] = 0.0; }
        let mut sweeps = 0;
        let kk: usize = std::env::var("K").map(|x| x.parse().unwrap()).unwrap_or(4);
        let mut own: Vec<u32> = Vec::new();
        if mode >= 7 {
            // Dijkstra over mesh edges from the group's first source
            let mut dist = vec![f32::INFINITY; n];
            let mut heap = std::collections::BinaryHeap::new();
            dist[srcs[0] as usize] = 0.0;
            heap.push((std::cmp::Reverse(0u32), srcs[0]));
            while let Some((std::cmp::Reverse(db), u)) = heap.pop() {
                let du = f32::from_bits(db);
                if du > dist[u as usize] { continue; }
                for k in t.stencil_offsets[u as usize] as usize..t.stencil_offsets[u as usize + 1] as usize {
                    for (j, &w) in t.stencil_inputs[k].iter().enumerate() {
                        let len = if j == 0 { geo[k].d1 } else { geo[k].d2 };
                        let nd = du + len;
                        if nd < dist[w as usize] { dist[w as usize] = nd; heap.push((std::cmp::Reverse(nd.to_bits()), w)); }
                    }
                }
            }
            own = order_by(&dist);
            if std::env::var("BFS").is_ok() {
                let mut hop = vec![u32::MAX; n]; let mut q = std::collections::VecDeque::new();
                hop[srcs[0] as usize] = 0; q.push_back(srcs[0]); own.clear();
                while let Some(u) = q.pop_front() { own.push(u);
                    for k in t.stencil_offsets[u as usize] as usize..t.stencil_offsets[u as usize + 1] as usize {
                        for &w in &t.stencil_inputs[k] { if hop[w as usize] == u32::MAX { hop[w as usize] = hop[u as usize] + 1; q.push_back(w); } } } }
                for v in 0..n as u32 { if hop[v as usize] == u32::MAX { own.push(v); } }
            }
            if std::env::var("EXACT").is_ok() { let (row, _) = solver.solve_rows(&[srcs[0]]); own = order_by(&row); }
        }
        loop {
            if mode >= 3 && sweeps == kk {
                let key: Vec<f32> = (0..n).map(|v| if mode == 3 { d[v][0] } else { (0..8).map(|l| d[v][l]).fold(f32::INFINITY, f32::min) }).collect();
                own = order_by(&key);
            }
            let own_rev: Vec<u32> = if mode >= 10 { own.iter().rev().copied().collect() } else { Vec::new() };
            let o: &Vec<u32> = if mode == 10 { &own } else if mode == 11 { if sweeps % 2 == 0 { &own } else { &own_rev } }
                else if mode == 12 { match sweeps % 4 { 0 => &own, 2 => &own_rev, _ => &standard[(sweeps / 2) % standard.len()] } }
                else if mode == 7 { if sweeps == 0 { &own } else { &standard[(sweeps - 1) % standard.len()] } }
                else if mode == 8 { if sweeps % 2 == 0 { &own } else { &standard[(sweeps / 2) % standard.len()] } }
                else if mode == 9 { if sweeps % 3 == 0 { &own } else { &standard[(sweeps - sweeps / 3 - 1) % standard.len()] } }
                else if mode >= 3 && sweeps >= kk { &own } else if mode == 2 && nrefs > 0 { &ref_orders[best_ref] } else if sweeps < seq.len() { seq[sweeps] } else { &standard[(sweeps - seq.len()) % standard.len()] };
            let mut changed = false;
            for &v in o {
                let v = v as usize;
                let mut best = d[v];
                for k in t.stencil_offsets[v] as usize..t.stencil_offsets[v+1] as usize {
                    let [a, b] = t.stencil_inputs[k];
                    for l in 0..8 { let u = upd(&geo[k], d[a as usize][l], d[b as usize][l]); if u < best[l] { best[l] = u; } }
                }
                for l in 0..8 { if best[l] < d[v][l] { if d[v][l] - best[l] > t.tolerance[v] { changed = true; } d[v][l] = best[l]; } }
            }
            sweeps += 1;
            if sweeps > 300 { break; }
            if gi == pick[3] { let mut cnt = 0; let fin = solver.solve_rows(srcs).0; let mut mx = 0f32; for l in 0..8 { for v in 0..n { let e = (d[v][l] - fin[l*n+v]).abs(); if e > 1e-5 { cnt += 1; } mx = mx.max(e); } } eprintln!("sweep {sweeps} wrong {cnt} max {mx}"); }
            if !changed { break; }
        }
        tot += sweeps; mx = mx.max(sweeps);
    }
    println!("n {n} refs {nrefs} mode {mode} mean group sweeps {:.1} max {mx}", tot as f64 / pick.len() as f64);
}
