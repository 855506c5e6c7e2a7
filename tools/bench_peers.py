"""All-pairs geodesic distances: isoscope's CLI against the loops users write in Python today,
timed in the same run on the same mesh, with accuracy against exact geodesics on a row sample.

A dev tool: `pip install potpourri3d pygeodesic scipy numpy`, and a release build of isoscope.

    python3 tools/bench_peers.py MESH.off [--isoscope target/release/isoscope] [--threads 2]

Peers: potpourri3d's MeshHeatMethodDistanceSolver (prefactored once, one solve per source — the
loop users write), and scipy.sparse.csgraph.dijkstra on the edge graph (all sources in one call).
Prints wall times, ratios against isoscope's FIM, and mean relative error against exact MMP
(pygeodesic) on 20 evenly spaced rows.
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
    a = ap.parse_args()
    v, f = read_off(a.mesh)
    n = len(v)
    rows, exact = exact_rows(v, f)

    results = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "D.npy")
        for backend in ["fim", "fmm", "dijkstra"]:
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
    d = heat_loop(v, f)
    dt = time.time() - t
    results.append(("potpourri3d heat method, loop over sources", dt, rel_err(d, exact, rows)))
    del d

    t = time.time()
    d = dijkstra_all(v, f)
    dt = time.time() - t
    results.append(("scipy csgraph.dijkstra, all sources", dt, rel_err(d, exact, rows)))

    base = results[0][1]
    print(f"{a.mesh}: {n} vertices, all pairs")
    print(f"| method | wall s | time / isoscope FIM | mean rel. error vs exact |")
    print(f"|---|---|---|---|")
    for name, dt, err in results:
        print(f"| {name} | {dt:.2f} | {dt / base:.2f}× | {100 * err:.2f} % |")


if __name__ == "__main__":
    main()
