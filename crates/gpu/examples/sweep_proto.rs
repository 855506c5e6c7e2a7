// Scratch: dense Gauss-Seidel sweeps (no active list), counting sweeps to convergence.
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
    let shape = shapes::creature_with_vertices(target, 0.5);
    let mesh = &shape.mesh;
    let topo = Topology::build(mesh);
    let n = mesh.vertex_count();
    let solver = FimSolver::new(mesh, &topo, FimOptions::default());
    let t = solver.tables();
    let geo: Vec<CornerGeometry> = t.stencil_frames.iter().map(|f| CornerGeometry::from_frame(f[0], f[1], f[2])).collect();
    // orderings: sort by projection on directions
    let pos: Vec<[f32; 3]> = (0..n).map(|v| { let p = mesh.positions[v]; [p[0] as f32, p[1] as f32, p[2] as f32] }).collect();
    let all: Vec<[f32; 3]> = vec![[1.,0.,0.],[0.,1.,0.],[0.,0.,1.],[1.,1.,1.],[1.,-1.,1.],[-1.,1.,1.],[1.,1.,-1.]];
    let set = std::env::var("DIRS").unwrap_or("0123456".into());
    let dirs: Vec<[f32;3]> = set.chars().map(|c| all[c.to_digit(10).unwrap() as usize]).collect();
    let mut orders: Vec<Vec<u32>> = Vec::new();
    let mode = std::env::args().nth(2).unwrap_or("dirs".into());
    if mode.starts_with("geo") {
        let k: usize = mode[3..].parse().unwrap();
        let mut refs = vec![0u32];
        let mut mind = vec![f32::INFINITY; n];
        let mut rows = Vec::new();
        for i in 0..k+1 {
            let (r, _) = solver.solve_rows(&[refs[i]]);
            for v in 0..n { mind[v] = mind[v].min(r[v]); }
            rows.push(r);
            let far = (0..n).max_by(|&a, &b| mind[a].partial_cmp(&mind[b]).unwrap()).unwrap();
            refs.push(far as u32);
        }
        for r in rows.iter().skip(1) {
            let mut o: Vec<u32> = (0..n as u32).collect();
            o.sort_by(|&a, &b| r[a as usize].partial_cmp(&r[b as usize]).unwrap());
            let mut rv = o.clone(); rv.reverse();
            orders.push(o); orders.push(rv);
        }
    } else if mode == "index" {
        let o: Vec<u32> = (0..n as u32).collect();
        let mut r = o.clone(); r.reverse();
        orders.push(o); orders.push(r);
    } else {
        for d in &dirs {
            let mut o: Vec<u32> = (0..n as u32).collect();
            o.sort_by(|&a, &b| { let pa = pos[a as usize]; let pb = pos[b as usize];
                let ka = pa[0]*d[0]+pa[1]*d[1]+pa[2]*d[2]; let kb = pb[0]*d[0]+pb[1]*d[1]+pb[2]*d[2]; ka.partial_cmp(&kb).unwrap() });
            let mut r = o.clone(); r.reverse();
            orders.push(o); orders.push(r);
        }
    }
    // groups of 8 sources, lock step, with vertex locking (union over lanes)
    // dependents: vertex u -> vertices w reading u
    let mut deps: Vec<Vec<u32>> = vec![Vec::new(); n];
    for w in 0..n { for k in t.stencil_offsets[w] as usize..t.stencil_offsets[w+1] as usize { let [a,b]=t.stencil_inputs[k]; deps[a as usize].push(w as u32); deps[b as usize].push(w as u32);} }
    for d in deps.iter_mut() { d.sort(); d.dedup(); }
    let lock = std::env::args().nth(3).is_some();
    let groups = 10;
    let (mut tot_sweeps, mut tot_evals, mut tot_checks) = (0usize, 0usize, 0usize);
    let (mut nchanged, mut nmarks, mut nvisits) = (0usize, 0usize, 0usize);
    for gi in 0..groups {
        let srcs: Vec<u32> = (0..8).map(|i| ((gi * 8 + i) * n / (groups * 8)) as u32).collect();
        let mut d = vec![[1e30f32; 8]; n];
        let mut dirty = vec![false; n];
        for (l, &s) in srcs.iter().enumerate() { d[s as usize][l] = 0.0; for &w in &deps[s as usize] { dirty[w as usize] = true; } }
        let mut sweeps = 0;
        loop {
            let o = &orders[sweeps % orders.len()];
            let mut changed = false;
            for &v in o {
                let v = v as usize;
                tot_checks += 1;
                if lock && !dirty[v] { continue; }
                nvisits += 1;
                dirty[v] = false;
                let mut best = d[v];
                for k in t.stencil_offsets[v] as usize..t.stencil_offsets[v+1] as usize {
                    tot_evals += 1;
                    let [a, b] = t.stencil_inputs[k];
                    for l in 0..8 { let u = upd(&geo[k], d[a as usize][l], d[b as usize][l]); if u < best[l] { best[l] = u; } }
                }
                let mut ch = false;
                for l in 0..8 { if best[l] < d[v][l] { if d[v][l] - best[l] > t.tolerance[v] { ch = true; } d[v][l] = best[l]; } }
                if ch { changed = true; nchanged += 1; nmarks += deps[v].len(); for &w in &deps[v] { dirty[w as usize] = true; } }
            }
            sweeps += 1;
            if !changed { break; }
        }
        tot_sweeps += sweeps;
    }
    println!("per group per n: evaluated {:.2} changed {:.2} marks {:.2}", nvisits as f64 / groups as f64 / n as f64, nchanged as f64 / groups as f64 / n as f64, nmarks as f64 / groups as f64 / n as f64);
    println!("n {n} stencils {} group sweeps {:.1} evals/group {:.0} ({:.1} sweeps-equiv) checks/group {:.0}", t.stencil_inputs.len(), tot_sweeps as f64 / groups as f64, tot_evals as f64 / groups as f64, tot_evals as f64 / groups as f64 / t.stencil_inputs.len() as f64, tot_checks as f64 / groups as f64);
    let _ = fim_check(&solver);
    let (row, _) = solver.solve_rows(&[7]);
    let (e, sw) = emulate(&solver, n, 7);
    let mx = (0..n).map(|v| (row[v] - e[v]).abs()).fold(0f32, f32::max);
    println!("emulated sweeps {sw} maxdiff {mx}");
    let above = (0..n).filter(|&v| e[v] > row[v] + 1e-4).count();
    let below = (0..n).filter(|&v| e[v] < row[v] - 1e-4).count();
    let unr = (0..n).filter(|&v| e[v] >= 1e29).count();
    println!("above {above} below {below} unreached {unr}");
    for v in [0usize, 7, 8, 100, 1000, 1500] { println!("v {v} fim {} emu {}", row[v], e[v]); }
    let t = solver.tables();
    let recs = isoscope_gpu::sweep::sweep_records(&t, &isoscope_gpu::sweep::orderings(&solver));
    println!("records {} stencils {}", recs.len() / 4, t.stencil_inputs.len());
    {
        let total = recs.len() / 4;
        let (mut prev, mut v) = (0u32, 0u32);
        let (mut ok, mut bad) = (0, 0);
        for r in &recs[..total] {
            if r[0] & (1 << 31) != 0 { prev = r[0] & !(1 << 31); v = r[1]; continue; }
            let next = r[0];
            let p = |i: u32| mesh.positions[i as usize];
            let g = CornerGeometry::new(p(prev), p(next), p(v));
            let e = f32::from_bits(r[1]); let al = f32::from_bits(r[2]);
            if (g.edge - e).abs() < 1e-5 && (g.along - al).abs() < 1e-5 { ok += 1 } else { bad += 1; if bad < 5 { println!("bad: prev {prev} next {next} v {v} true {:?} rec {e} {al}", (g.edge, g.along, g.height)); } }
            prev = next;
        }
        println!("frames ok {ok} bad {bad}");
    }
    for r in &recs[..12] { println!("{:?} {:?}", r, [f32::from_bits(r[1]), f32::from_bits(r[2]), f32::from_bits(r[3])]); }
}
fn fim_check(_s: &FimSolver) {}

#[allow(dead_code)]
pub fn emulate(solver: &FimSolver, n: usize, src: u32) -> (Vec<f32>, usize) {
    let t = solver.tables();
    let orders = isoscope_gpu::sweep::orderings(solver);
    let recs = isoscope_gpu::sweep::sweep_records(&t, &orders);
    let total = recs.len() / 8;
    let mut d = vec![1e30f32; n];
    d[src as usize] = 0.0;
    let mut sweep = 0;
    loop {
        let dir = sweep % 8;
        let mut changed = false;
        let (mut cur, mut old, mut best, mut tol, mut prev) = (u32::MAX, 1e30f32, 1e30f32, 0f32, 1e30f32);
        for pos in 0..=total {
            let (v, word) = if pos < total {
                let r = pos;
                let w = recs[dir * total + r];
                (if w[0] & (1 << 31) != 0 { w[1] } else { cur }, w)
            } else { (u32::MAX, [0; 4]) };
            let start = word[0] & (1 << 31) != 0;
            if v != cur {
                if cur != u32::MAX && best < old { d[cur as usize] = best; if old - best > tol { changed = true; } }
                if v == u32::MAX { break; }
                cur = v; tol = f32::from_bits(word[2]); old = d[v as usize]; best = old;
            }
            let tt = d[(word[0] & !(1 << 31)) as usize];
            let g = CornerGeometry::from_frame(f32::from_bits(word[1]), f32::from_bits(word[2]), f32::from_bits(word[3]));
            let q = upd(&g, prev, tt);
            if !start { best = best.min(q); }
            prev = tt;
        }
        sweep += 1;
        if !changed { break; }
    }
    (d, sweep)
}
