// Batched multi-source eikonal solve by ordered Gauss–Seidel sweeps, one subgroup per group of 8
// sources. Driven by crates/gpu/src/sweep.rs (kernel `Sweep`), which explains the scheme, the
// orderings and when the kernel is used.
//
// A workgroup is one group: 8 invocations, one per lane (source), which must fall in one subgroup.
// A sweep re-solves every vertex in place from all its stencils (the CPU engine's stencils and
// local solver), the vertices in one ordering: the group's own ordering (the fast-marching order
// from its sources) for the first own_sweeps sweeps, then that for even sweeps and the mesh's
// fixed orderings in turn for odd ones. A group
// stops after a sweep in which no lane's value fell by more than its vertex's tolerance. Every
// lane runs the same loops over the same stencils; nothing is shared but the stop.
//
// Memory is in textures, not storage buffers: llvmpipe (Mesa's software Vulkan) turns an image
// load into one vector gather, a storage-buffer load into a loop over the lanes. A texture of
// 2^width_log2 texels per row is indexed linearly (`texel`).
//
// llvmpipe also runs every branch whether or not a lane takes it, so what is done once per sweep
// or per vertex sits in its own loop level, never behind a branch of the innermost loop.

struct Params {
    // Vertices of the mesh.
    n: u32,
    // Source groups (of LANES) in this batch.
    groups: u32,
    // Fixed orderings of the mesh.
    lists: u32,
    // Texel where the groups' own orderings begin in `orders`.
    own_base: u32,
    // Loop trips a group may spend in one dispatch before it pauses at a vertex boundary; the host
    // re-dispatches until all groups converge. Mesa's llvmpipe ends all loops of an invocation
    // silently once they have run 65535 trips in all (LP_MAX_TGSI_LOOP_ITERATIONS, one counter
    // for every loop, a trip counted also where no lane runs the body), so the driver keeps this
    // well below that; on any device it bounds the time of a dispatch. A vertex costs its record
    // count plus one (the inner loop's trips, its exit trip included, and the vertex's own).
    budget: u32,
    // log2 of the row width of every texture.
    width_log2: u32,
    // Sweeps in the group's own ordering before odd sweeps take the fixed orderings.
    own_sweeps: u32,
    pad0: u32,
}

const UNREACHED: f32 = 1e30;
const LANES: u32 = 8u;
const NONE: u32 = 0xffffffffu;
// Set in a record's first word where a chain of stencils starts.
const START: u32 = 0x80000000u;

// Per-group state words, so that a group can pause at a vertex boundary and resume.
const STATE_WORDS: u32 = 4u;
const S_RUNNING: u32 = 0u;   // 1 while the group runs
const S_SWEEP: u32 = 1u;     // sweeps finished
const S_POS: u32 = 2u;       // vertices of the current sweep done
const S_CHANGED: u32 = 3u;   // lanes whose values fell by more than the tolerance in this sweep
// Control words: [0] groups still running, [1] most sweeps of a group, [2], [3] vertex solves
// (low and high words), [4] dispatches cut short.
const CTRL_RUNNING: u32 = 0u;
const CTRL_SWEEPS: u32 = 1u;
const CTRL_UPDATES_LO: u32 = 2u;
const CTRL_UPDATES_HI: u32 = 3u;
const CTRL_CUT: u32 = 4u;

@group(0) @binding(0) var<uniform> params: Params;
// Each vertex's records, 4 words each, from its head: the head is [its first chain's first vertex
// | START, the vertex, its tolerance (f32 bits), the vertex's number of records]; then per stencil
// the chain's next vertex x and the frame (edge, along, height; f32 bits) of the stencil from the
// chain's vertex before x to x, or [a new chain's first vertex | START, …].
@group(0) @binding(1) var records: texture_storage_2d<rgba32uint, read>;
// Head texels in sweep order: fixed ordering l at texels l·n .. l·n + n; group g's own ordering
// at own_base + g·n.
@group(0) @binding(2) var orders: texture_storage_2d<r32uint, read>;
// The source vertex of each lane of the batch (groups × LANES; NONE: an unused lane).
@group(0) @binding(3) var<storage, read> batch_sources: array<u32>;

// Distances: texel (g·n + v)·LANES + lane.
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

// Runs every running group for up to params.budget loop trips, pausing at the first vertex
// boundary after that.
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
    let n = params.n;
    let row = g * n;
    var sweep = state[sw + S_SWEEP];
    var pos = state[sw + S_POS];
    var changed = (state[sw + S_CHANGED] & (1u << lane)) != 0u;
    var running = 1u;
    var spent = 0u;
    var solves = 0u;
    // llvmpipe's loop limit ends every loop of the invocation at its next trip once it is spent,
    // as if it had exited: `clean` is set only where the outer loop exits by itself, `cut` where
    // an inner loop ended without its exit condition. Either way the host reports it.
    var clean = false;
    var cut = false;
    // Sweeps; each a loop over vertices, each a loop over the vertex's records.
    loop {
        // The group's own ordering; after own_sweeps, odd sweeps take the fixed orderings in turn.
        let own = sweep < params.own_sweeps || (sweep & 1u) == 0u;
        let first = select((sweep / 2u) % params.lists * n, params.own_base + row, own);
        loop {
            if (pos >= n || spent >= params.budget) {
                break;
            }
            let at_head = textureLoad(orders, texel(first + pos)).x;
            let head = textureLoad(records, texel(at_head));
            let v = head.y;
            let tol = bitcast<f32>(head.z);
            let count = head.w;
            let at = (row + v) * LANES + lane;
            let old = load_dist(at);
            var best = old;
            var prev = load_dist((row + (head.x & ~START)) * LANES + lane);
            var k = 1u;
            loop {
                if (k >= count) {
                    break;
                }
                // The chain's next vertex and the stencil from the one before it, or (START) a
                // new chain's first vertex.
                let word = textureLoad(records, texel(at_head + k));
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
                k += 1u;
            }
            // The limit ends a loop without its exit condition.
            cut = cut || k < count;
            store_dist(at, best);
            changed = changed || old - best > tol;
            solves += 1u;
            spent += count + 1u;
            pos += 1u;
        }
        cut = cut || (pos < n && spent < params.budget);
        if (pos < n) {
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
        if (!clean || cut) {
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
