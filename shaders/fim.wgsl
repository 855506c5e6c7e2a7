// Batched multi-source Fast Iterative Method on a triangle mesh: one (source, vertex) pair per
// invocation, S sources × n vertices per batch. Driven by crates/gpu/src/fim.rs, which documents
// the scheme; in short, per iteration:
//
//   solve   (indirect) every active pair re-solves its vertex from all its stencils, reading the
//           distances of the previous iteration, into `pending` (Jacobi: no writes to `dist`);
//   commit  (indirect) every active pair that fell keeps its new value; where it fell by more than
//           the vertex's tolerance, the pairs whose stencils read it join the next active list
//           (once each: `stamp` holds the iteration that last queued a pair);
//   advance (one invocation) the next list's length becomes the current one, the indirect
//           arguments are written from it, the consumed list's counter is reset.
//
// Distances are f32; UNREACHED marks pairs no front has reached. The local solver is the CPU
// engine's default (isoscope_geodesic::local_solver::update_virtual_source_edge_lanes) on the same
// stencils, obtuse corners unfolded, with the derived geometry computed as in
// CornerGeometry::from_frame.

struct Params {
    // Vertices of the mesh.
    n: u32,
    // Sources in this batch.
    sources: u32,
    // sources × n: the pairs of this batch.
    total: u32,
    // Padding to 16 bytes.
    _pad: u32,
}

const UNREACHED: f32 = 1e30;
const WORKGROUP: u32 = 64u;
// Most workgroups along one dimension of a dispatch (the WebGPU default limit).
const MAX_GROUPS_X: u32 = 65535u;

// Control words: [0], [1] the lengths of lists 0 and 1; the iteration; the current list length;
// the pair updates so far (low and high words).
const CTRL_ITER: u32 = 2u;
const CTRL_CURRENT: u32 = 3u;
const CTRL_UPDATES_LO: u32 = 4u;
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
// The source vertex of each row of the batch.
@group(0) @binding(7) var<storage, read> batch_sources: array<u32>;

// Distances, row-major: dist[s * n + v].
@group(1) @binding(0) var<storage, read_write> dist: array<f32>;
// Iteration that last queued each pair (0: never).
@group(1) @binding(1) var<storage, read_write> stamp: array<atomic<u32>>;
// The new value of each active pair, by list position.
@group(1) @binding(2) var<storage, read_write> pending: array<f32>;
// Control words (see CTRL_*).
@group(1) @binding(3) var<storage, read_write> ctrl: array<atomic<u32>, 8>;
// Indirect dispatch arguments (x, y, z) for the current list; a group of its own, bound only for
// `advance`, because a buffer may not be written and read as indirect arguments in one dispatch.
@group(3) @binding(0) var<storage, read_write> dispatch_args: array<u32, 3>;

// The active list being consumed and the one being filled.
@group(2) @binding(0) var<storage, read> list_in: array<u32>;
@group(2) @binding(1) var<storage, read_write> list_out: array<u32>;
// x: index of list_in's counter in ctrl; y: index of list_out's counter.
@group(2) @binding(2) var<uniform> lists: vec4<u32>;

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

// Resets the control words for a new batch.
@compute @workgroup_size(1)
fn begin() {
    atomicStore(&ctrl[0], 0u);
    atomicStore(&ctrl[1], 0u);
    atomicStore(&ctrl[CTRL_ITER], 1u);
    atomicStore(&ctrl[CTRL_CURRENT], 0u);
    atomicStore(&ctrl[CTRL_UPDATES_LO], 0u);
    atomicStore(&ctrl[CTRL_UPDATES_HI], 0u);
}

// Every pair of the batch unreached.
@compute @workgroup_size(64)
fn fill(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    if (i < params.total) {
        dist[i] = UNREACHED;
    }
}

// Each source at 0; the pairs whose stencils read it form the first active list (list_out).
@compute @workgroup_size(64)
fn seed(@builtin(global_invocation_id) gid: vec3<u32>) {
    let s = gid.x;
    if (s >= params.sources) {
        return;
    }
    let base = s * params.n;
    let src = batch_sources[s];
    dist[base + src] = 0.0;
    let iter = atomicLoad(&ctrl[CTRL_ITER]);
    for (var k = dependent_offsets[src]; k < dependent_offsets[src + 1u]; k++) {
        let idx = base + dependents[k];
        if (atomicMax(&stamp[idx], iter) < iter) {
            let slot = atomicAdd(&ctrl[lists.y], 1u);
            list_out[slot] = idx;
        }
    }
}

// Jacobi re-solve of every active pair into `pending`.
@compute @workgroup_size(64)
fn solve(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
         @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    if (i >= atomicLoad(&ctrl[CTRL_CURRENT])) {
        return;
    }
    let e = list_in[i];
    let s = e / params.n;
    let v = e - s * params.n;
    let base = s * params.n;
    var best = dist[e];
    for (var k = stencil_offsets[v]; k < stencil_offsets[v + 1u]; k++) {
        let ab = stencil_inputs[k];
        best = min(best, local_update(stencil_frames[k], dist[base + ab.x], dist[base + ab.y]));
    }
    pending[i] = best;
}

// Keeps the fallen values; queues the dependents of pairs that fell by more than the tolerance.
@compute @workgroup_size(64)
fn commit(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
          @builtin(local_invocation_id) lid: vec3<u32>) {
    let i = linear_id(wid, nwg, lid);
    if (i >= atomicLoad(&ctrl[CTRL_CURRENT])) {
        return;
    }
    let e = list_in[i];
    let fresh = pending[i];
    let old = dist[e];
    if (!(fresh < old)) {
        return;
    }
    dist[e] = fresh;
    let s = e / params.n;
    let v = e - s * params.n;
    if (old - fresh <= tolerance[v]) {
        return;
    }
    let base = s * params.n;
    let iter = atomicLoad(&ctrl[CTRL_ITER]);
    for (var k = dependent_offsets[v]; k < dependent_offsets[v + 1u]; k++) {
        let idx = base + dependents[k];
        if (atomicMax(&stamp[idx], iter) < iter) {
            let slot = atomicAdd(&ctrl[lists.y], 1u);
            list_out[slot] = idx;
        }
    }
}

// The filled list becomes current: its length, the indirect arguments for it, the next iteration.
@compute @workgroup_size(1)
fn advance() {
    let count = atomicLoad(&ctrl[lists.y]);
    atomicStore(&ctrl[CTRL_CURRENT], count);
    atomicStore(&ctrl[lists.x], 0u);
    // Count only iterations that will run: a converged batch's queued empty dispatches do not.
    if (count > 0u) {
        atomicAdd(&ctrl[CTRL_ITER], 1u);
    }
    let lo = atomicLoad(&ctrl[CTRL_UPDATES_LO]);
    atomicStore(&ctrl[CTRL_UPDATES_LO], lo + count);
    if (lo + count < lo) {
        atomicAdd(&ctrl[CTRL_UPDATES_HI], 1u);
    }
    let groups = (count + WORKGROUP - 1u) / WORKGROUP;
    let gx = min(groups, MAX_GROUPS_X);
    var gy = 1u;
    if (gx > 0u) {
        gy = (groups + gx - 1u) / gx;
    }
    dispatch_args[0] = gx;
    dispatch_args[1] = gy;
    dispatch_args[2] = 1u;
}
