// Batched multi-source Fast Iterative Method on a triangle mesh. Driven by crates/gpu/src/fim.rs,
// which documents the scheme.
//
// Layout: the sources of a batch come in groups of LANES (8); a tile is (group g, vertex v) and
// holds the 8 distances of v from the group's sources side by side, dist[(g·n + v)·8 + lane], so
// 8 consecutive invocations work on one tile: the same vertex, the same stencils, 32 contiguous
// bytes (the GPU form of the CPU engine's struct-of-arrays lanes). Active tiles are listed with a
// mask of their active lanes.
//
// One iteration:
//   advance (1 invocation)  the list filled by the last commit becomes current; indirect
//                           arguments for 8 invocations per tile;
//   solve   (indirect)      each active (tile, lane) re-solves its vertex from all its stencils,
//                           reading the distances as they were when the iteration began, into
//                           `pending` (Jacobi: nothing writes `dist` meanwhile);
//   commit  (indirect)      a lane whose value fell keeps it; where it fell by more than the
//                           vertex's tolerance, the same lane of every tile whose stencils read
//                           the vertex is activated for the next iteration (its mask bit set, the
//                           tile listed once: `stamp` holds the iteration that last listed it).
//
// A lane's values depend only on its own source, never on scheduling or the other lanes, so
// results are bit-identical for any batch size or grouping. UNREACHED marks pairs no front has
// reached. The local solver is the CPU engine's default
// (isoscope_geodesic::local_solver::update_virtual_source_edge_lanes) on the same stencils
// (obtuse corners unfolded), with the derived geometry computed as in CornerGeometry::from_frame.

struct Params {
    // Vertices of the mesh.
    n: u32,
    // Source groups (of LANES) in this batch.
    groups: u32,
    // groups × n: the tiles of this batch.
    tiles: u32,
    // Padding to 16 bytes.
    _pad: u32,
}

const UNREACHED: f32 = 1e30;
const LANES: u32 = 8u;
const WORKGROUP: u32 = 64u;
// Most workgroups along one dimension of a dispatch (the WebGPU default limit).
const MAX_GROUPS_X: u32 = 65535u;

// Control words.
const CTRL_ITER: u32 = 2u;        // iteration, from 1
const CTRL_CURRENT: u32 = 3u;     // tiles in the current list
const CTRL_UPDATES_LO: u32 = 4u;  // tiles solved so far (low and high words)
const CTRL_UPDATES_HI: u32 = 5u;

@group(0) @binding(0) var<uniform> params: Params;
// Stencils of vertex v: stencil_offsets[v] .. stencil_offsets[v + 1].
@group(0) @binding(1) var<storage, read> stencil_offsets: array<u32>;
// The two vertices a stencil reads (x1, x2).
@group(0) @binding(2) var<storage, read> stencil_inputs: array<vec2<u32>>;
// The stencil's frame: edge length, along, height (x3 in the frame x2 = 0, x1 = (edge, 0)), 0.
@group(0) @binding(3) var<storage, read> stencil_frames: array<vec4<f32>>;
// Vertices whose stencils read vertex u: dependents[dependent_offsets[u] .. dependent_offsets[u + 1]].
@group(0) @binding(4) var<storage, read> dependent_offsets: array<u32>;
@group(0) @binding(5) var<storage, read> dependents: array<u32>;
// Convergence tolerance of each vertex (relative tolerance × mean incident edge length).
@group(0) @binding(6) var<storage, read> tolerance: array<f32>;
// The source vertex of each lane of the batch (groups × LANES; 0xffffffff: an unused lane).
@group(0) @binding(7) var<storage, read> batch_sources: array<u32>;

// Distances: dist[(g·n + v)·LANES + lane].
@group(1) @binding(0) var<storage, read_write> dist: array<f32>;
// The new value of each active (tile, lane), by list position: pending[i·LANES + lane].
@group(1) @binding(1) var<storage, read_write> pending: array<f32>;
// Active lanes of each tile (bit per lane), set by commit, taken by solve.
@group(1) @binding(2) var<storage, read_write> mask: array<atomic<u32>>;
// Iteration that last listed each tile (0: never).
@group(1) @binding(3) var<storage, read_write> stamp: array<atomic<u32>>;
// Control words (see CTRL_*); [0], [1] are the lengths of lists 0 and 1.
@group(1) @binding(4) var<storage, read_write> ctrl: array<atomic<u32>, 8>;

// The tile list being consumed and the one being filled, and their counters' indices in ctrl.
@group(2) @binding(0) var<storage, read> list_in: array<u32>;
@group(2) @binding(1) var<storage, read_write> list_out: array<u32>;
@group(2) @binding(2) var<uniform> lists: vec4<u32>;

// Indirect dispatch arguments (x, y, z) for the current list; a group of its own, bound only for
// `advance`, because a buffer may not be written and read as indirect arguments in one dispatch.
@group(3) @binding(0) var<storage, read_write> dispatch_args: array<u32, 3>;

// The virtual-source update with the two edge updates as fallback: the value at x3 from t1 at x1
// and t2 at x2, for a stencil with frame f.
fn local_update(f: vec4<f32>, t1: f32, t2: f32) -> f32 {
    let edge = f.x;
    let along = f.y;
    let height = f.z;
    let inv_edge = 1.0 / edge;
    let a1 = along - edge;
    let d1 = sqrt(a1 * a1 + height * height);
    let d2 = sqrt(along * along + height * height);
    let by_edge = min(t1 + d1, t2 + d2);
    if (t1 >= UNREACHED || t2 >= UNREACHED) {
        return by_edge;
    }
    // The point source at distance t1 from x1 and t2 from x2, on the far side of the edge.
    let sx = 0.5 * ((t2 - t1) * (t2 + t1) * inv_edge + edge);
    // (t2 − sx)(t2 + sx), as on the CPU: exact cancellation near the edge's line.
    let sy2 = (t2 - sx) * (t2 + sx);
    let sy = -sqrt(max(sy2, 0.0));
    let dy = height - sy;
    let dx = along - sx;
    // The line from the source to x3 crosses the edge's line at sx + dx·(−sy)/dy.
    let cross_num = sx * dy - dx * sy;
    let point = sqrt(dx * dx + dy * dy);
    let ok = sy2 > 0.0 && cross_num >= 0.0 && cross_num <= edge * dy;
    return select(by_edge, min(point, by_edge), ok);
}

fn linear_id(wid: vec3<u32>, nwg: vec3<u32>, lid: vec3<u32>) -> u32 {
    return (wid.y * nwg.x + wid.x) * WORKGROUP + lid.x;
}

// Activates `lane` of tile `t` for the next iteration, listing the tile if it is not yet.
fn activate(t: u32, lane: u32, iter: u32) {
    atomicOr(&mask[t], 1u << lane);
    if (atomicMax(&stamp[t], iter) < iter) {
        let slot = atomicAdd(&ctrl[lists.y], 1u);
        list_out[slot] = t;
    }
}

// Resets the control words for a new batch.
@compute @workgroup_size(1)
fn begin() {
    for (var i = 0u; i < 8u; i++) {
        atomicStore(&ctrl[i], 0u);
    }
    atomicStore(&ctrl[CTRL_ITER], 1u);
}

// Every pair of the batch unreached.
@compute @workgroup_size(64)
fn fill(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    if (i < params.tiles * LANES) {
        dist[i] = UNREACHED;
    }
}

// Each source at 0; its lane of the tiles whose stencils read it forms the first list (list_out).
@compute @workgroup_size(64)
fn seed(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= params.groups * LANES) {
        return;
    }
    let src = batch_sources[i];
    if (src == 0xffffffffu) {
        return;
    }
    let g = i / LANES;
    let lane = i % LANES;
    dist[(g * params.n + src) * LANES + lane] = 0.0;
    let iter = atomicLoad(&ctrl[CTRL_ITER]);
    for (var k = dependent_offsets[src]; k < dependent_offsets[src + 1u]; k++) {
        activate(g * params.n + dependents[k], lane, iter);
    }
}

// The filled list becomes current: its length, the indirect arguments, the next iteration.
@compute @workgroup_size(1)
fn advance() {
    let count = atomicLoad(&ctrl[lists.y]);
    atomicStore(&ctrl[CTRL_CURRENT], count);
    atomicStore(&ctrl[lists.x], 0u);
    // Count only iterations that run: a converged batch's queued chunk runs empty.
    if (count > 0u) {
        atomicAdd(&ctrl[CTRL_ITER], 1u);
    }
    let lo = atomicLoad(&ctrl[CTRL_UPDATES_LO]);
    atomicStore(&ctrl[CTRL_UPDATES_LO], lo + count);
    if (lo + count < lo) {
        atomicAdd(&ctrl[CTRL_UPDATES_HI], 1u);
    }
    let groups = (count * LANES + WORKGROUP - 1u) / WORKGROUP;
    let gx = min(groups, MAX_GROUPS_X);
    var gy = 1u;
    if (gx > 0u) {
        gy = (groups + gx - 1u) / gx;
    }
    dispatch_args[0] = gx;
    dispatch_args[1] = gy;
    dispatch_args[2] = 1u;
}

// Jacobi re-solve of every active (tile, lane) into `pending`; an inactive lane keeps its value.
@compute @workgroup_size(64)
fn solve(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
         @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    let slot = i / LANES;
    if (slot >= atomicLoad(&ctrl[CTRL_CURRENT])) {
        return;
    }
    let lane = i % LANES;
    let t = list_in[slot];
    let g = t / params.n;
    let v = t - g * params.n;
    let row = g * params.n;
    var best = dist[t * LANES + lane];
    // Take this lane's activation (commit sets the bits of the next iteration afterwards).
    let bit = 1u << lane;
    if ((atomicAnd(&mask[t], ~bit) & bit) != 0u) {
        for (var k = stencil_offsets[v]; k < stencil_offsets[v + 1u]; k++) {
            let ab = stencil_inputs[k];
            let t1 = dist[(row + ab.x) * LANES + lane];
            let t2 = dist[(row + ab.y) * LANES + lane];
            best = min(best, local_update(stencil_frames[k], t1, t2));
        }
    }
    pending[i] = best;
}

// Keeps the fallen values; activates this lane of the dependents where a value fell by more
// than the tolerance.
@compute @workgroup_size(64)
fn commit(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    let slot = i / LANES;
    if (slot >= atomicLoad(&ctrl[CTRL_CURRENT])) {
        return;
    }
    let lane = i % LANES;
    let t = list_in[slot];
    let fresh = pending[i];
    let old = dist[t * LANES + lane];
    if (!(fresh < old)) {
        return;
    }
    dist[t * LANES + lane] = fresh;
    let g = t / params.n;
    let v = t - g * params.n;
    if (old - fresh <= tolerance[v]) {
        return;
    }
    let iter = atomicLoad(&ctrl[CTRL_ITER]);
    for (var k = dependent_offsets[v]; k < dependent_offsets[v + 1u]; k++) {
        activate(g * params.n + dependents[k], lane, iter);
    }
}
