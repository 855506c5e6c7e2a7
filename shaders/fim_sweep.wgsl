// Batched multi-source eikonal solve by ordered Gauss–Seidel sweeps, one subgroup per group of 8
// sources. Driven by crates/gpu/src/sweep.rs (kernel `Sweep`), which says when it is used.
//
// Layout as in fim.wgsl: a tile is (group g, vertex v) and holds the 8 distances of v from the
// group's sources, dist[(g·n + v)·8 + lane]. A workgroup is one group: 8 invocations, one per
// lane, which must fall in one subgroup (the driver checks the adapter's subgroup sizes).
//
// The scheme: the same stencils and local solver as the CPU engine, but no active list. A sweep
// re-solves every vertex in place from all its stencils, the vertices in the order of their
// projection on one of a few directions, forwards or backwards (sweep s: direction (s / 2) mod D,
// backwards when s is odd). Information travels along a whole ordering in one sweep, so a group
// converges in a few dozen sweeps; a group stops after a sweep in which no lane's value fell by
// more than its vertex's tolerance. Every lane runs the same loop over the same stencils (the
// control flow is uniform across the subgroup: nothing to agree on but the stop), which is what
// a software rasteriser's SIMD runs fastest; the price is re-solving converged vertices.
//
// The stencils of one direction are stored in sweep order (forwards), 8 words each: the vertex
// they update, the two vertices they read and the frame and derived geometry. A sweep walks them
// keeping the vertex being solved in registers and writes it when the next vertex begins.

struct Params {
    // Vertices of the mesh.
    n: u32,
    // Source groups (of LANES) in this batch.
    groups: u32,
    // Stencils of the mesh (one direction's records).
    records: u32,
    // Directions (orderings).
    directions: u32,
    // Loop trips a group may spend in one dispatch before it pauses at a vertex boundary (the
    // host re-dispatches until all groups converge). Mesa's llvmpipe ends every loop of an
    // invocation silently after 65535 trips in all (LP_MAX_TGSI_LOOP_ITERATIONS): the main loop
    // is the kernel's only loop, one trip per stencil, so the driver keeps this below that; on
    // any device it bounds the time of a dispatch.
    budget: u32,
    // log2 of the width of the distance and record textures.
    width_log2: u32,
    pad1: u32,
    pad2: u32,
}

const UNREACHED: f32 = 1e30;
const LANES: u32 = 8u;
const NONE: u32 = 0xffffffffu;
// Set in a record's first word where a chain starts.
const START: u32 = 0x80000000u;

// Per-group state words, so that a group can pause at a vertex boundary and resume.
const STATE_WORDS: u32 = 4u;
const S_RUNNING: u32 = 0u;   // 1 while the group runs
const S_SWEEP: u32 = 1u;     // sweeps finished
const S_POS: u32 = 2u;       // records of the current sweep done
const S_CHANGED: u32 = 3u;   // lanes whose values fell by more than the tolerance in this sweep
// Control words: [0] groups still running, [1] most sweeps of a group, [2], [3] tile solves
// (low and high words), [4] dispatches cut short.
const CTRL_RUNNING: u32 = 0u;
const CTRL_SWEEPS: u32 = 1u;
const CTRL_UPDATES_LO: u32 = 2u;
const CTRL_UPDATES_HI: u32 = 3u;
const CTRL_CUT: u32 = 4u;

@group(0) @binding(0) var<uniform> params: Params;
// Record r of direction d in 8 words, records[(d·records + r)·8 ..]: the vertex it updates, the
// two it reads (x1, x2), then as f32 bits the frame (edge length, along, height) and |x3 − x1|,
// |x3 − x2| (CornerGeometry::from_frame's values). Lane j loads word j and the lanes share them
// by subgroupBroadcast.
@group(0) @binding(1) var records: texture_storage_2d<rgba32uint, read>;
// The source vertex of each lane of the batch (groups × LANES; NONE: an unused lane).
@group(0) @binding(2) var<storage, read> batch_sources: array<u32>;

// Distances: dist[(g·n + v)·LANES + lane].
@group(1) @binding(0) var dist: texture_storage_2d<r32float, read_write>;
// Per-group state (STATE_WORDS each).
@group(1) @binding(1) var<storage, read_write> state: array<u32>;
// Control words read back by the host.
@group(1) @binding(2) var<storage, read_write> ctrl: array<atomic<u32>, 8>;

// The virtual-source update with the two edge updates as fallback (as in fim.wgsl).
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

// Texel i of a texture laid out row-major in rows of 2^width_log2.
fn texel(i: u32) -> vec2<u32> {
    return vec2<u32>(i & ((1u << params.width_log2) - 1u), i >> params.width_log2);
}

fn load_dist(i: u32) -> f32 {
    return textureLoad(dist, texel(i)).x;
}

fn store_dist(i: u32, x: f32) {
    textureStore(dist, texel(i), vec4<f32>(x, 0.0, 0.0, 0.0));
}

fn group_id(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.y * nwg.x + wid.x;
}

// Every pair of the batch unreached: one invocation per (tile, lane).
@compute @workgroup_size(64)
fn fill(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) lid: u32) {
    let i = group_id(wid, nwg) * 64u + lid;
    if (i < params.groups * params.n * LANES) {
        store_dist(i, UNREACHED);
    }
}

// Starts every group: each source at 0, the state reset.
@compute @workgroup_size(8)
fn seed(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) lane: u32) {
    let g = group_id(wid, nwg);
    if (g >= params.groups) {
        return;
    }
    let own = batch_sources[g * LANES + lane];
    if (own != NONE) {
        store_dist((g * params.n + own) * LANES + lane, 0.0);
    }
    let running = subgroupBallot(own != NONE).x != 0u;
    if (lane < STATE_WORDS) {
        state[g * STATE_WORDS + lane] = select(0u, 1u, running && lane == S_RUNNING);
    }
    if (lane == 0u && running) {
        atomicAdd(&ctrl[CTRL_RUNNING], 1u);
    }
}

// Runs every running group for up to params.budget loop trips (a trip per stencil), pausing at
// the first vertex boundary after that.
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
    let row = g * params.n;
    let total = params.records;
    var sweep = state[sw + S_SWEEP];
    var pos = state[sw + S_POS];
    var changed = (state[sw + S_CHANGED] & (1u << lane)) != 0u;
    var running = 1u;
    var spent = 0u;
    var solves = 0u;
    // Set where the loop ends by itself: still false after it, llvmpipe's loop limit cut it short
    // and the group's results would be wrong; the host reports it.
    var clean = false;
    // Sweeps; each a loop over vertices, each a loop over the vertex's records. llvmpipe runs
    // every branch whether or not a lane takes it, so what is done once per vertex or per sweep
    // sits in its own loop level, not behind a branch of the innermost loop.
    loop {
        let d = sweep % params.directions;
        let first = d * total;
        loop {
            if (pos >= total || spent >= params.budget) {
                break;
            }
            // The vertex's head: its first chain's start, the vertex, its tolerance, its records.
            let head = textureLoad(records, texel(first + pos));
            let v = head.y;
            let tol = bitcast<f32>(head.z);
            let count = head.w;
            let at = (row + v) * LANES + lane;
            let old = load_dist(at);
            var best = old;
            var prev = load_dist((row + (head.x & ~START)) * LANES + lane);
            for (var k = 1u; k < count; k++) {
                // The chain's next vertex and the stencil from the one before it, or (START) a
                // new chain's first vertex.
                let word = textureLoad(records, texel(first + pos + k));
                let t = load_dist((row + (word.x & ~START)) * LANES + lane);
                let edge = bitcast<f32>(word.y);
                let along = bitcast<f32>(word.z);
                let height = bitcast<f32>(word.w);
                let a1 = along - edge;
                let d1 = sqrt(a1 * a1 + height * height);
                let d2 = sqrt(along * along + height * height);
                let q = local_update(edge, along, height, 1.0 / edge, d1, d2, prev, t);
                best = select(min(best, q), best, (word.x & START) != 0u);
                prev = t;
            }
            store_dist(at, best);
            changed = changed || old - best > tol;
            solves += 1u;
            spent += count + 1u;
            pos += count;
        }
        if (pos < total) {
            // Paused within the sweep.
            clean = true;
            break;
        }
        // The sweep is over.
        sweep += 1u;
        pos = 0u;
        spent += 1u;
        let any = subgroupBallot(changed).x;
        changed = false;
        if (any == 0u) {
            running = 0u;
            clean = true;
            break;
        }
        if (spent >= params.budget) {
            clean = true;
            break;
        }
    }
    let mine = subgroupBallot(changed).x;
    if (lane == 0u) {
        state[sw + S_RUNNING] = running;
        state[sw + S_SWEEP] = sweep;
        state[sw + S_POS] = pos;
        state[sw + S_CHANGED] = mine;
        if (!clean) {
            atomicAdd(&ctrl[CTRL_CUT], 1u);
        }
        atomicMax(&ctrl[CTRL_SWEEPS], sweep);
        let lo = atomicAdd(&ctrl[CTRL_UPDATES_LO], solves);
        if (lo + solves < lo) {
            atomicAdd(&ctrl[CTRL_UPDATES_HI], 1u);
        }
        if (running == 0u) {
            atomicSub(&ctrl[CTRL_RUNNING], 1u);
        }
    }
}
