"""All-pairs geodesic distances: isoscope's CLI against the loops users write in Python today,
timed in the same run on the same mesh, with accuracy against exact geodesics on a row sample.

A dev tool: `pip install potpourri3d pygeodesic scipy numpy cholespy`, and a release build of isoscope.

    python3 tools/bench_peers.py MESH.off [--isoscope target/release/isoscope] [--threads 2]
                                 [--skip fim,loop,dijkstra]

Peers: the heat method batched (Crane et al. 2013: cotan Laplacian, one CHOLMOD factorisation of
each of its two systems with cholespy, then all sources as multi-right-hand-side solves in blocks —
the fastest accurate peer), potpourri3d's MeshHeatMethodDistanceSolver (prefactored once, one
solve per source — the loop users write), and scipy.sparse.csgraph.dijkstra on the edge graph
(all sources in one call). Prints wall times, ratios against isoscope's default engine (fmm), and
mean relative error against exact MMP (pygeodesic) on 20 evenly spaced rows.
"""
import argparse
import os
import subprocess
import tempfile
import time

import numpy as np
import potpourri3d as pp3d
import pygeodesic.geodesic as geodesic
import scipy.sparse as sp
from cholespy import CholeskySolverD, MatrixType
from scipy.sparse.csgraph import dijkstra

from exact_geodesics import read_off


def rel_err(d, exact, rows):
    """Mean |d − d_exact| / d_exact over the exact rows (`rows` of `d`)."""
    mask = exact > 0
    return float(np.mean(np.abs(d[rows][mask] - exact[mask]) / exact[mask]))


def exact_rows(v, f):
    """20 evenly spaced source rows and their exact MMP geodesics (pygeodesic)."""
    n = len(v)
    rows = np.unique(np.round(np.linspace(0, n - 1, 20)).astype(np.int64))
    alg = geodesic.PyGeodesicAlgorithmExact(v, f.astype(np.int32))
    exact = np.stack([alg.geodesicDistances(np.array([s]), None)[0] for s in rows]).astype(np.float64)
    return rows, exact


def heat_loop(v, f):
    """All pairs as users loop them with potpourri3d: prefactored once, one solve per source."""
    n = len(v)
    solver = pp3d.MeshHeatMethodDistanceSolver(v, f)
    d = np.empty((n, n), dtype=np.float32)
    for s in range(n):
        d[s] = solver.compute_distance(s)
    return d


def cotan_operators(v, f):
    """The cotan Laplacian L (positive semi-definite), lumped masses, and per-face gradient and
    divergence operators of the heat method: G (3F × n, ∇u per face, x/y/z blocks) and
    Dv (n × 3F, integrated divergence of a per-face field), all scipy sparse."""
    n = len(v)
    p = [v[f[:, k]] for k in range(3)]
    nrm = np.cross(p[1] - p[0], p[2] - p[0])
    dbl = np.linalg.norm(nrm, axis=1)
    area = 0.5 * dbl
    unit = nrm / dbl[:, None]
    rows, cols, vals = [], [], []
    grad_rows, grad_cols, grad_vals = [], [], []
    nf = len(f)
    for k in range(3):
        i, j, o = f[:, k], f[:, (k + 1) % 3], f[:, (k + 2) % 3]
        # cot of the angle at o, opposite the edge (i, j).
        a, b = v[i] - v[o], v[j] - v[o]
        cot = np.einsum("ij,ij->i", a, b) / np.linalg.norm(np.cross(a, b), axis=1)
        w = 0.5 * cot
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [-w, -w, w, w]
        # ∇ of the hat function of o on each face: N × (edge opposite o) / (2 area).
        e = v[j] - v[i]
        g = np.cross(unit, e) / dbl[:, None]
        for c in range(3):
            grad_rows.append(c * nf + np.arange(nf))
            grad_cols.append(o)
            grad_vals.append(g[:, c])
    L = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    mass = np.bincount(f.ravel(), weights=np.repeat(area / 3.0, 3), minlength=n)
    G = sp.coo_matrix(
        (np.concatenate(grad_vals), (np.concatenate(grad_rows), np.concatenate(grad_cols))), shape=(3 * nf, n)
    ).tocsr()
    # Integrated divergence: −Gᵀ A (A = face areas), so that Dv G = −L.
    Dv = (-(G.T) @ sp.diags(np.tile(area, 3))).tocsr()
    return L, mass, G, Dv


def heat_batched(v, f, block=64):
    """All pairs by the heat method as a batched solver: (M + tL) and L (+ a tiny shift) each
    factorised once by CHOLMOD (cholespy), then `block` sources per multi-right-hand-side solve (64 was the fastest of 32–512 here);
    t = mean edge length² (Crane et al.); each row shifted so that its source reads 0."""
    n = len(v)
    L, mass, G, Dv = cotan_operators(v, f)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    h = np.mean(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1))
    heat = (sp.diags(mass) + h * h * L).tocoo()
    poisson = (L + 1e-8 * sp.diags(mass)).tocoo()

    def factor(m):
        return CholeskySolverD(n, m.row.astype(np.int32), m.col.astype(np.int32), m.data.astype(np.float64), MatrixType.COO)

    heat_solver, poisson_solver = factor(heat), factor(poisson)
    nf = len(f)
    d = np.empty((n, n), dtype=np.float32)
    for s0 in range(0, n, block):
        src = np.arange(s0, min(n, s0 + block))
        b = np.zeros((n, len(src)))
        b[src, np.arange(len(src))] = 1.0
        u = np.empty_like(b)
        heat_solver.solve(b, u)
        g = (G @ u).reshape(3, nf, len(src))
        g /= np.maximum(np.linalg.norm(g, axis=0), 1e-300)[None]
        div = Dv @ (-g).reshape(3 * nf, len(src))
        phi = np.empty_like(div)
        poisson_solver.solve(np.ascontiguousarray(div), phi)
        # L φ = ∇·X with L positive: φ is −distance up to a constant.
        phi = -phi
        phi -= phi[src, np.arange(len(src))][None, :]
        d[src] = phi.T
    return d


def dijkstra_all(v, f):
    """All pairs by scipy's Dijkstra on the edge graph, every source in one call."""
    n = len(v)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    w = np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1)
    g = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    g = g.maximum(g.T)
    return dijkstra(g, directed=False).astype(np.float32)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh")
    ap.add_argument("--isoscope", default="target/release/isoscope")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip", default="", help="comma list of methods left out: fim, loop, dijkstra")
    a = ap.parse_args()
    skip = set(filter(None, a.skip.split(",")))
    v, f = read_off(a.mesh)
    n = len(v)
    rows, exact = exact_rows(v, f)

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "D.npy")
        for backend in ["fmm", "fim", "dijkstra"]:
            if backend != "fmm" and backend in skip:
                continue
            t = time.time()
            subprocess.run(
                [a.isoscope, "-q", "distances", a.mesh, "-o", out, "--backend", backend, "--threads", str(a.threads)],
                check=True,
            )
            dt = time.time() - t
            d = np.load(out)
            results.append((f"isoscope {backend} ({a.threads} threads)", dt, rel_err(d, exact, rows)))
            del d

    t = time.time()
    d = heat_batched(v, f)
    dt = time.time() - t
    results.append(("heat method batched (cholespy, 64 sources a solve)", dt, rel_err(d, exact, rows)))
    del d

    if "loop" not in skip:
        t = time.time()
        d = heat_loop(v, f)
        dt = time.time() - t
        results.append(("potpourri3d heat method, loop over sources", dt, rel_err(d, exact, rows)))
        del d

    if "dijkstra" not in skip:
        t = time.time()
        d = dijkstra_all(v, f)
        dt = time.time() - t
        results.append(("scipy csgraph.dijkstra, all sources", dt, rel_err(d, exact, rows)))

    base = results[0][1]
    print(f"{a.mesh}: {n} vertices, all pairs")
    print(f"| method | wall s | time / isoscope fmm | mean rel. error vs exact |")
    print(f"|---|---|---|---|")
    for name, dt, err in results:
        print(f"| {name} | {dt:.2f} | {dt / base:.2f}× | {100 * err:.2f} % |")


if __name__ == "__main__":
    main()
