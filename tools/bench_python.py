"""isoscope's Python package against the distance loops users write in Python today, in one run
on the same meshes: wall time and mean relative error against exact geodesics.

A dev tool: in a virtualenv with `pip install ./python potpourri3d pygeodesic scipy cholespy`,

    python tools/bench_python.py MESH [MESH…] [--threads 2]

Per mesh (read with isoscope, passed to every method as the same V, F arrays):
`isoscope.distances(isoscope.Mesh(V, F))` (all pairs, fast marching, in process); the heat
method batched (cholespy: both systems factorised once, 64 sources a solve); potpourri3d's MeshHeatMethodDistanceSolver, prefactored once, one solve per source (the loop
users write); scipy.sparse.csgraph.dijkstra on the edge graph (all sources in one call). Error:
mean |d − d_exact| / d_exact on 20 evenly spaced rows, exact MMP from pygeodesic.
"""
import argparse
import time

import isoscope
from bench_peers import dijkstra_all, exact_rows, heat_batched, heat_loop, rel_err


def bench(path, threads):
    m = isoscope.load(path)
    v, f = m.vertices, m.faces
    n = len(v)
    rows, exact = exact_rows(v, f)

    out = []
    t = time.perf_counter()
    d = isoscope.distances(isoscope.Mesh(v, f), backend="fmm", threads=threads)
    out.append(("isoscope.distances (fmm, all pairs)", time.perf_counter() - t, rel_err(d, exact, rows)))
    del d

    t = time.perf_counter()
    d = heat_batched(v, f)
    out.append(("heat method batched (cholespy)", time.perf_counter() - t, rel_err(d, exact, rows)))
    del d

    t = time.perf_counter()
    d = heat_loop(v, f)
    out.append(("potpourri3d heat method, loop over sources", time.perf_counter() - t, rel_err(d, exact, rows)))
    del d

    t = time.perf_counter()
    d = dijkstra_all(v, f)
    out.append(("scipy csgraph.dijkstra, all sources", time.perf_counter() - t, rel_err(d, exact, rows)))

    base = out[0][1]
    print(f"\n{path}: {n} vertices, all pairs, {threads} threads for isoscope")
    print("| method | wall s | time / isoscope | mean rel. error vs exact |")
    print("|---|---|---|---|")
    for name, dt, err in out:
        print(f"| {name} | {dt:.2f} | {dt / base:.1f}× | {100 * err:.2f} % |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    for path in a.meshes:
        bench(path, a.threads)


if __name__ == "__main__":
    main()
