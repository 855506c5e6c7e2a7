"""Correspondence side by side: isoscope against pyFM (WKS + functional map + ZoomOut), with and
without its orientation term, on the same pairs with the same evaluation.

A dev tool: `pip install pyfmaps numpy scipy`, and a release build of isoscope.

    python3 tools/bench_correspondence.py ../shared/data/bcicp5k/faust/test_pairs.txt \
        [--half report] [--limit 8] [--isoscope target/release/isoscope] [--cache DIR]

Evaluation (as `isoscope benchmark`): per pair, the mean over the listed ground-truth points of
d_Y(π(p), π_gt(p)) / √area(Y), with D_Y from `isoscope distances` (computed once per shape into
--cache, not timed); "counted" takes the direct truth, "forgiven" the better of the direct and
the symmetric truth (`corres/B.sym.vts`) for the map as a whole; a flip is a map whose
symmetric error is the smaller. Times are wall seconds per pair from the two mesh files:
isoscope's `correspond` (its distances, spectra and map) and pyFM's preprocess + fit + ZoomOut.
The halves follow the fixed split of docs/PROTOCOL.md.

pyFM settings (the usual ones for 5k meshes): WKS, 100 descriptors, every 5th kept, 120
eigenpairs; a 30 × 30 map with w_descr 1, w_lap 0.01, w_dcomm 0.1 (and w_orient 0.1 for
"+ orientation"); ZoomOut 30 → 100 (nit 70, step 1).
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def half(name):
    """The fixed split (docs/PROTOCOL.md): FAUST 000-024 and TOSCA cat/horse tune."""
    if name.startswith("tr_reg_"):
        return "tuning" if int(name[7:]) < 25 else "report"
    cls = name.rstrip("0123456789")
    return "tuning" if cls in ("cat", "horse") else "report"


def pair_half(a, b):
    return "tuning" if half(a) == half(b) == "tuning" else "report"


def read_ids(path):
    return np.loadtxt(path, dtype=np.int64).reshape(-1) - 1


def read_off(path):
    with open(path) as f:
        words = f.read().split()
    i = 1 if words[0] == "OFF" else 0
    nv, nf = int(words[i]), int(words[i + 1])
    i += 3
    v = np.array(words[i:i + 3 * nv], dtype=np.float64).reshape(nv, 3)
    i += 3 * nv
    f = np.array(words[i:i + 4 * nf], dtype=np.int64).reshape(nf, 4)[:, 1:]
    return v, f


def area(v, f):
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1).sum()


def evaluate(dy, sqrt_area, m, px, ty, fy):
    direct = dy[m[px], ty] / sqrt_area
    sym = dy[m[px], fy] / sqrt_area
    flipped = sym.mean() < direct.mean()
    forgiven = sym if flipped else direct
    return {
        "counted": float(direct.mean()),
        "within_counted": float((direct <= 0.25).mean()),
        "forgiven": float(forgiven.mean()),
        "within_forgiven": float((forgiven <= 0.25).mean()),
        "flipped": bool(flipped),
    }


def run_isoscope(exe, x, y, out):
    t = time.time()
    subprocess.run([exe, "correspond", x, y, "-o", out, "-q"], check=True,
                   stdout=subprocess.DEVNULL)
    dt = time.time() - t
    return np.loadtxt(out, dtype=np.int64), dt


def run_pyfm(x, y, orient):
    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    t = time.time()
    mx, my = TriMesh(*read_off(x)), TriMesh(*read_off(y))
    # p2p_21 maps mesh2's vertices to mesh1's: a map X → Y takes Y as mesh1.
    model = FunctionalMapping(my, mx)
    model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5, k_process=120)
    model.fit(K=(30, 30), w_descr=1, w_lap=1e-2, w_dcomm=1e-1, w_orient=0.1 if orient else 0)
    model.zoomout_refine(nit=70, step=1)
    m = np.asarray(model.get_p2p(), dtype=np.int64)
    return m, time.time() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pairs")
    ap.add_argument("--data", help="meshes and corres/ (default: the pairs file's folder)")
    ap.add_argument("--half", default="report", choices=["tuning", "report", "all"])
    ap.add_argument("--limit", type=int, default=0, help="at most this many pairs (evenly spaced)")
    ap.add_argument("--isoscope", default="target/release/isoscope")
    ap.add_argument("--cache", default="/tmp/isoscope-peer-cache")
    ap.add_argument("--json", help="also write the per-pair results here")
    a = ap.parse_args()
    data = a.data or os.path.dirname(a.pairs)
    pairs = [l.split() for l in open(a.pairs) if l.strip() and not l.startswith("#")]
    if a.half != "all":
        pairs = [p for p in pairs if pair_half(*p) == a.half]
    if a.limit and len(pairs) > a.limit:
        pairs = [pairs[i] for i in np.linspace(0, len(pairs) - 1, a.limit).round().astype(int)]
    if not pairs:
        sys.exit(f"{a.pairs}: no pairs in the {a.half} half")
    os.makedirs(a.cache, exist_ok=True)
    methods = ["isoscope", "pyFM WKS + ZoomOut", "pyFM WKS + orientation + ZoomOut"]
    rows = []
    for x_name, y_name in pairs:
        x = os.path.join(data, x_name + ".off")
        y = os.path.join(data, y_name + ".off")
        dpath = os.path.join(a.cache, y_name + ".npy")
        if not os.path.exists(dpath):
            subprocess.run([a.isoscope, "distances", y, "-o", dpath, "-q"], check=True)
        dy = np.load(dpath, mmap_mode="r")
        vy, fy_ = read_off(y)
        sqrt_area = np.sqrt(area(vy, fy_))
        px = read_ids(os.path.join(data, "corres", x_name + ".vts"))
        ty = read_ids(os.path.join(data, "corres", y_name + ".vts"))
        sy = read_ids(os.path.join(data, "corres", y_name + ".sym.vts"))
        out = os.path.join(a.cache, "map.txt")
        for method in methods:
            if method == "isoscope":
                m, dt = run_isoscope(a.isoscope, x, y, out)
            else:
                m, dt = run_pyfm(x, y, orient="orientation" in method)
            r = evaluate(dy, sqrt_area, m, px, ty, sy)
            r.update(method=method, x=x_name, y=y_name, seconds=dt)
            rows.append(r)
            print(f"{x_name} → {y_name}  {method:34s} counted {r['counted']:.4f} "
                  f"forgiven {r['forgiven']:.4f} {'flip ' if r['flipped'] else ''}{dt:.1f} s",
                  file=sys.stderr, flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    print(f"\n{len(pairs)} pairs of {a.pairs} ({a.half} half), 2 cores, one pair at a time\n")
    print("| method | mean error, flips counted | ≤ 0.25 counted | flips | mean error, forgiven "
          "| ≤ 0.25 forgiven | s / pair (median) |")
    print("|---|---|---|---|---|---|---|")
    for method in methods:
        rs = [r for r in rows if r["method"] == method]
        mean = lambda k: np.mean([r[k] for r in rs])
        print(f"| {method} | {mean('counted'):.4f} | {100 * mean('within_counted'):.1f} % | "
              f"{sum(r['flipped'] for r in rs)} | {mean('forgiven'):.4f} | "
              f"{100 * mean('within_forgiven'):.1f} % | "
              f"{np.median([r['seconds'] for r in rs]):.1f} |")


if __name__ == "__main__":
    main()
