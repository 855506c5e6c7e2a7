// Batched multi-source Fast Iterative Method, one subgroup per group of 8 sources: the CPU
// engine's active-list algorithm (isoscope_geodesic::FimSolver::solve_batch) run by the 8 lanes
// of a subgroup in lock step. Driven by crates/gpu/src/fim.rs (kernel `Lanes`), which documents
// when it is used instead of the Jacobi kernel in fim.wgsl.
//
// Layout as in fim.wgsl: a tile is (group g, vertex v) and holds the 8 distances of v from the
// group's sources, dist[(g·n + v)·8 + lane]. A workgroup is one group: 8 invocations, one per
// lane, which must fall in one subgroup (the driver checks the adapter's subgroup sizes).
//
// Lanes never read each other's distances. Everything else a group keeps (the active mask of each
// tile, the bitmaps of active vertices, the list of converged vertices) is uniform across its 8
// invocations: every invocation computes it from the same loads and from subgroupBallot of the
// lanes' decisions, and writes the same value, so no invocation depends on seeing another's
// store and no barrier is needed.
//
// One iteration of a group (as on the CPU):
//   1. every active (vertex, lane) is re-solved in place from all its stencils, the vertices in
//      increasing index order (a scan of the current bitmap: a Gauss–Seidel sweep); lanes whose
//      value changed by at most the vertex's tolerance converge there;
//   2. for every vertex where lanes converged, each vertex w with a stencil reading it where those
//      lanes are inactive is re-solved from those stencils; a lane whose value falls is activated
//      at w. The next bitmap holds the still-active and the activated vertices.
// A lane's updates are its own active vertices in increasing order reading its own values, so its
// results do not depend on which sources share its group or batch.

struct Params {
    // Vertices of the mesh.
    n: u32,
    // Source groups (of LANES) in this batch.
    groups: u32,
    // 32-bit words of one bitmap of n vertices.
    words: u32,
    // Loop trips a group may spend in one dispatch before it pauses (the host re-dispatches
    // until all groups converge). Mesa's llvmpipe ends every loop of an invocation silently after
    // 65535 trips in all (LP_MAX_TGSI_LOOP_ITERATIONS), so the driver keeps this below that, less
    // the largest step; on any device it bounds the time of a dispatch. llvmpipe runs both sides
    // of every branch under a lane mask, so a loop in code that no lane runs still costs a trip:
    // the counts below are upper bounds that include those (see SPARE).
    budget: u32,
}

const UNREACHED: f32 = 1e30;
const LANES: u32 = 8u;
// Loop trips charged for the loops of the branches not taken (llvmpipe runs them masked, a trip
// each): per trip of `run`'s loop, per vertex swept, per readers step.
const SPARE: u32 = 12u;

// Per-group state words, so that a group can pause anywhere between two steps and resume.
const STATE_WORDS: u32 = 8u;
const S_HALF: u32 = 0u;       // which half of the group's bitmaps is current
const S_RUNNING: u32 = 1u;    // 1 while the group runs
const S_ITER: u32 = 2u;       // iterations finished
const S_PHASE: u32 = 3u;      // 0: the sweep (1.), 1: the readers (2.)
const S_WORD: u32 = 4u;       // the sweep's next bitmap word
const S_CONVERGED: u32 = 5u;  // entries in the converged list
const S_NEXT: u32 = 6u;       // the readers' next converged entry
const S_ANY: u32 = 7u;        // 1 once the next bitmap has a vertex
// Control words: [0] groups still running, [1] most iterations of a group, [2], [3] tile solves
// (low and high words), [4] group dispatches cut short.
const CTRL_RUNNING: u32 = 0u;
const CTRL_ITER: u32 = 1u;
const CTRL_UPDATES_LO: u32 = 2u;
const CTRL_UPDATES_HI: u32 = 3u;
const CTRL_CUT: u32 = 4u;         // dispatches of a group that the loop limit cut short

@group(0) @binding(0) var<uniform> params: Params;
// Stencils of vertex v: stencil_offsets[v] .. stencil_offsets[v + 1].
@group(0) @binding(1) var<storage, read> stencil_offsets: array<u32>;
// Stencil k in 8 words, stencils[8k .. 8k + 8]: the two vertices it reads (x1, x2), then as f32
// bits its frame (edge length, along, height) and the CPU engine's derived geometry (1 / edge,
// |x3 − x1|, |x3 − x2|, as CornerGeometry::from_frame computes them). Lane j loads word j and
// the lanes share them by subgroupBroadcast: one load of 32 contiguous bytes per stencil instead
// of eight loads of the same words by every lane.
@group(0) @binding(2) var<storage, read> stencils: array<u32>;
// The stencils that read vertex u, as runs: one per vertex w owning such stencils, runs
// reader_offsets[u] .. reader_offsets[u + 1], in ascending w. Run h is readers[2h] = w and
// readers[2h + 1] = where its stencil ids start in `readers`; they end where run h + 1's start.
@group(0) @binding(3) var<storage, read> reader_offsets: array<u32>;
@group(0) @binding(4) var<storage, read> readers: array<u32>;
// Convergence tolerance of each vertex (absolute).
@group(0) @binding(5) var<storage, read> tolerance: array<f32>;
// The source vertex of each lane of the batch (groups × LANES; 0xffffffff: an unused lane).
@group(0) @binding(6) var<storage, read> batch_sources: array<u32>;

// Distances: dist[(g·n + v)·LANES + lane].
@group(1) @binding(0) var<storage, read_write> dist: array<f32>;
// Active lanes of each tile (bit per lane).
@group(1) @binding(1) var<storage, read_write> mask: array<u32>;
// Two bitmaps of active vertices per group: bits[(g·2 + half)·words + word].
@group(1) @binding(2) var<storage, read_write> bits: array<u32>;
// The vertices where lanes converged in this iteration, per group: conv[g·n + i] = v·256 + lanes.
@group(1) @binding(3) var<storage, read_write> conv: array<u32>;
// Per-group state (STATE_WORDS each).
@group(1) @binding(4) var<storage, read_write> state: array<u32>;
// Control words read back by the host.
@group(1) @binding(5) var<storage, read_write> ctrl: array<atomic<u32>, 8>;

// The virtual-source update with the two edge updates as fallback (as in fim.wgsl), from the
// stencil's frame and derived geometry.
fn local_update(edge: f32, along: f32, height: f32, inv_edge: f32, d1: f32, d2: f32, t1: f32,
                t2: f32) -> f32 {
    let by_edge = min(t1 + d1, t2 + d2);
    if (t1 >= UNREACHED || t2 >= UNREACHED) {
        return by_edge;
    }
    let sx = 0.5 * ((t2 - t1) * (t2 + t1) * inv_edge + edge);
    let sy2 = (t2 - sx) * (t2 + sx);
    let sy = -sqrt(max(sy2, 0.0));
    let dy = height - sy;
    let dx = along - sx;
    let cross_num = sx * dy - dx * sy;
    let point = sqrt(dx * dx + dy * dy);
    let ok = sy2 > 0.0 && cross_num >= 0.0 && cross_num <= edge * dy;
    return select(by_edge, min(point, by_edge), ok);
}

// Stencil k's update of this lane (row: the group's first tile). Every lane of the subgroup must
// call it together (the lanes share the stencil's words).
fn stencil(k: u32, row: u32, lane: u32) -> f32 {
    let word = stencils[k * LANES + lane];
    let a = subgroupBroadcast(word, 0u);
    let b = subgroupBroadcast(word, 1u);
    let edge = bitcast<f32>(subgroupBroadcast(word, 2u));
    let along = bitcast<f32>(subgroupBroadcast(word, 3u));
    let height = bitcast<f32>(subgroupBroadcast(word, 4u));
    let inv_edge = bitcast<f32>(subgroupBroadcast(word, 5u));
    let d1 = bitcast<f32>(subgroupBroadcast(word, 6u));
    let d2 = bitcast<f32>(subgroupBroadcast(word, 7u));
    let t1 = dist[(row + a) * LANES + lane];
    let t2 = dist[(row + b) * LANES + lane];
    return local_update(edge, along, height, inv_edge, d1, d2, t1, t2);
}

fn group_id(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.y * nwg.x + wid.x;
}

// Sets vertex v in the bitmap starting at word `base`.
fn mark(base: u32, v: u32) {
    let w = base + v / 32u;
    bits[w] = bits[w] | (1u << (v % 32u));
}

// Every pair of the batch unreached, masks and the converged lists cleared: one invocation per
// (tile, lane).
@compute @workgroup_size(64)
fn fill(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) lid: u32) {
    let i = group_id(wid, nwg) * 64u + lid;
    if (i >= params.groups * params.n * LANES) {
        return;
    }
    dist[i] = UNREACHED;
    if (i % LANES == 0u) {
        mask[i / LANES] = 0u;
    }
}

// Starts every group: its bitmaps cleared, each source at 0 and its lane activated at the
// vertices whose stencils read it (the first active set), its state reset.
@compute @workgroup_size(8)
fn seed(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) lane: u32) {
    let g = group_id(wid, nwg);
    if (g >= params.groups) {
        return;
    }
    let row = g * params.n;
    let words = params.words;
    let base = g * 2u * words;
    for (var w = lane; w < 2u * words; w += LANES) {
        bits[base + w] = 0u;
    }
    let own = batch_sources[g * LANES + lane];
    if (own != 0xffffffffu) {
        dist[(row + own) * LANES + lane] = 0.0;
    }
    var running = 0u;
    for (var k = 0u; k < LANES; k++) {
        let src = batch_sources[g * LANES + k];
        if (src == 0xffffffffu) {
            continue;
        }
        running = 1u;
        for (var h = reader_offsets[src]; h < reader_offsets[src + 1u]; h++) {
            let w = readers[2u * h];
            mask[row + w] = mask[row + w] | (1u << k);
            mark(base, w);
        }
    }
    let sw = g * STATE_WORDS;
    for (var k = 0u; k < STATE_WORDS; k++) {
        state[sw + k] = 0u;
    }
    state[sw + S_RUNNING] = running;
    if (lane == 0u && running != 0u) {
        atomicAdd(&ctrl[CTRL_RUNNING], 1u);
    }
}

// Step 1 for vertex v: its active lanes re-solved in place (`next`: the next bitmap's first word;
// `converged`, `any`: the group's counters); returns the loop trips spent.
fn sweep_vertex(row: u32, next: u32, v: u32, lane: u32, converged: ptr<function, u32>,
                any: ptr<function, u32>) -> u32 {
    let t = row + v;
    let m = mask[t];
    let first = stencil_offsets[v];
    let last = stencil_offsets[v + 1u];
    // Every lane solves (the stencils' words are shared); the active ones keep the result.
    var q = UNREACHED;
    for (var k = first; k < last; k++) {
        q = min(q, stencil(k, row, lane));
    }
    var done_here = false;
    if ((m & (1u << lane)) != 0u) {
        let at = t * LANES + lane;
        let old = dist[at];
        if (q < old) {
            dist[at] = q;
        }
        done_here = q >= old - tolerance[v];
    }
    let done = subgroupBallot(done_here).x;
    let rest = m & ~done;
    if (done != 0u) {
        mask[t] = rest;
        conv[row + *converged] = v * 256u + done;
        *converged += 1u;
    }
    if (rest != 0u) {
        mark(next, v);
        *any = 1u;
    }
    return 2u + SPARE + last - first;
}

// Step 2 for converged entry e: the readers of its vertex where its converged lanes are inactive,
// re-solved from the stencils that read it; returns the loop trips spent.
fn wake_readers(row: u32, next: u32, e: u32, lane: u32, any: ptr<function, u32>) -> u32 {
    let bit = 1u << lane;
    let u = e / 256u;
    let done = e % 256u;
    let h0 = reader_offsets[u];
    let runs = reader_offsets[u + 1u] - h0;
    // Lane j looks at run j of each chunk of 8: whether any converged lane is inactive at its w.
    for (var c = 0u; c < runs; c += LANES) {
        let j = c + lane;
        var w_j = 0u;
        var mw_j = 0u;
        var first_j = 0u;
        var last_j = 0u;
        var lanes_j = 0u;
        if (j < runs) {
            let h = h0 + j;
            w_j = readers[2u * h];
            first_j = readers[2u * h + 1u];
            last_j = readers[2u * h + 3u];
            mw_j = mask[row + w_j];
            lanes_j = done & ~mw_j;
        }
        // The runs with work, one at a time, their words shared from the lane that read them.
        var need = subgroupBallot(lanes_j != 0u).x;
        loop {
            if (need == 0u) {
                break;
            }
            let src = firstTrailingBit(need);
            need = need & (need - 1u);
            let w = subgroupShuffle(w_j, src);
            let mw = subgroupShuffle(mw_j, src);
            let lanes = subgroupShuffle(lanes_j, src);
            let first = subgroupShuffle(first_j, src);
            let last = subgroupShuffle(last_j, src);
            let tw = row + w;
            // Subgroup-uniform: every lane solves, the lanes not in `lanes` drop the result.
            var q = UNREACHED;
            for (var k = first; k < last; k++) {
                q = min(q, stencil(readers[k], row, lane));
            }
            var falls = false;
            if ((lanes & bit) != 0u) {
                let at = tw * LANES + lane;
                falls = q < dist[at];
                if (falls) {
                    dist[at] = q;
                }
            }
            let improve = subgroupBallot(falls).x;
            if (improve != 0u) {
                mask[tw] = mw | improve;
                mark(next, w);
                *any = 1u;
            }
        }
    }
    let ids = readers[2u * (h0 + runs) + 1u] - readers[2u * h0 + 1u];
    return 3u + SPARE + 3u * runs + ids;
}

// Runs every running group for up to params.budget loop trips, pausing between two steps.
@compute @workgroup_size(8)
fn run(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
       @builtin(local_invocation_index) lane: u32) {
    let g = group_id(wid, nwg);
    if (g >= params.groups) {
        return;
    }
    let sw = g * STATE_WORDS;
    if (state[sw + S_RUNNING] == 0u) {
        return;
    }
    let words = params.words;
    let row = g * params.n;
    // The group's state in registers while it runs.
    var half = state[sw + S_HALF];
    var iter = state[sw + S_ITER];
    var phase = state[sw + S_PHASE];
    var wd = state[sw + S_WORD];
    var converged = state[sw + S_CONVERGED];
    var i = state[sw + S_NEXT];
    var any = state[sw + S_ANY];
    var spent = 0u;
    var solves = 0u;
    var running = 1u;
    // Set where the loop ends by itself: still false after it, llvmpipe's loop limit cut it short
    // (a miscounted budget) and the group's results would be wrong; the host reports it.
    var clean = false;
    loop {
        if (spent >= params.budget) {
            clean = true;
            break;
        }
        spent += 1u + SPARE;
        let next = (g * 2u + 1u - half) * words;
        if (phase == 0u) {
            // 1. The sweep, a bitmap word at a time; a paused word keeps its unswept bits.
            if (wd >= words) {
                phase = 1u;
                i = 0u;
                continue;
            }
            let at = (g * 2u + half) * words + wd;
            var b = bits[at];
            loop {
                if (b == 0u || spent >= params.budget) {
                    break;
                }
                let v = wd * 32u + firstTrailingBit(b);
                b = b & (b - 1u);
                solves += 1u;
                spent += sweep_vertex(row, next, v, lane, &converged, &any);
            }
            bits[at] = b;
            if (b == 0u) {
                wd += 1u;
            }
        } else {
            // 2. The readers of the converged vertices, an entry at a time.
            if (i < converged) {
                solves += 1u;
                spent += wake_readers(row, next, conv[row + i], lane, &any);
                i += 1u;
                continue;
            }
            // The iteration is over: the next bitmap becomes current.
            iter += 1u;
            half = 1u - half;
            phase = 0u;
            wd = 0u;
            converged = 0u;
            if (any == 0u) {
                running = 0u;
                clean = true;
                break;
            }
            any = 0u;
        }
    }
    state[sw + S_HALF] = half;
    state[sw + S_ITER] = iter;
    state[sw + S_PHASE] = phase;
    state[sw + S_WORD] = wd;
    state[sw + S_CONVERGED] = converged;
    state[sw + S_NEXT] = i;
    state[sw + S_ANY] = any;
    state[sw + S_RUNNING] = running;
    if (lane == 0u) {
        if (!clean) {
            atomicAdd(&ctrl[CTRL_CUT], 1u);
        }
        atomicMax(&ctrl[CTRL_ITER], iter);
        let lo = atomicAdd(&ctrl[CTRL_UPDATES_LO], solves);
        if (lo + solves < lo) {
            atomicAdd(&ctrl[CTRL_UPDATES_HI], 1u);
        }
        if (running == 0u) {
            atomicSub(&ctrl[CTRL_RUNNING], 1u);
        }
    }
}
