#!/usr/bin/env python3
"""Full-resolution correspondence on the TOSCA originals (or any pairs with identity truth).

For each pair X Y, runs `isoscope correspond X Y --gt identity --json` (the multi-resolution
path: decimations, then the lift to every vertex) under /usr/bin/time, and reports

  * the lifted map's mean geodesic error (÷ √area Y, over up to 2,000 evenly spaced vertices,
    from distance rows) and its share within 0.25, flips counted;
  * the same for the decimations' map carried up (the 5k map before the lift);
  * whether the map is flipped, judged on the symmetric landmarks of
    `tosca/landmarks/<class>.{pid,sym.info}` (`isoscope evaluate` with the landmarks as truth
    and their left/right partners as the symmetric truth);
  * wall seconds and peak resident memory.

Usage: tools/bench_fullres.py PAIRS.txt --data DIR [--isoscope BIN] [--config C.json] [-o OUT.csv]
PAIRS.txt: two mesh names a line (tab or space separated), as `X Y` without `.off`.
"""

import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile


def landmark_truth(data, cls, tmp):
    """Writes 1-based .vts lists for a class's landmarks and their mirror partners."""
    pid = os.path.join(data, "landmarks", cls + ".pid")
    sym = os.path.join(data, "landmarks", cls + ".sym.info")
    if not (os.path.exists(pid) and os.path.exists(sym)):
        return None
    ids = [int(line.split()[0]) for line in open(pid) if line.strip()]
    partner = list(range(len(ids)))
    for line in open(sym):
        f = line.split()
        if len(f) == 2:
            a, b = int(f[0]), int(f[1])
            partner[a], partner[b] = b, a
    a = os.path.join(tmp, cls + ".vts")
    s = os.path.join(tmp, cls + ".sym.vts")
    with open(a, "w") as out:
        out.writelines(f"{i + 1}\n" for i in ids)
    with open(s, "w") as out:
        out.writelines(f"{ids[partner[k]] + 1}\n" for k in range(len(ids)))
    return a, s


def run(cmd):
    """Runs cmd under /usr/bin/time; returns (stdout, seconds, peak MB)."""
    timed = ["/usr/bin/time", "-f", "TIME %e %M"] + cmd
    p = subprocess.run(timed, capture_output=True, text=True)
    m = re.search(r"TIME ([0-9.]+) ([0-9]+)", p.stderr)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {p.returncode}\n{p.stderr[-2000:]}")
    return p.stdout, float(m.group(1)), int(m.group(2)) / 1024


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pairs")
    ap.add_argument("--data", required=True)
    ap.add_argument("--isoscope", default="target/release/isoscope")
    ap.add_argument("--config")
    ap.add_argument("-o", "--output")
    args = ap.parse_args()
    pairs = [l.split() for l in open(args.pairs) if l.strip()]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for x, y in pairs:
            cls = re.sub(r"\d+$", "", x)
            mx = os.path.join(args.data, x + ".off")
            my = os.path.join(args.data, y + ".off")
            out = os.path.join(tmp, "map.txt")
            cmd = [args.isoscope, "correspond", mx, my, "-o", out, "--gt", "identity", "--json"]
            if args.config:
                cmd += ["--config", args.config]
            text, secs, mb = run(cmd)
            r = json.loads(text)
            ev = r["evaluation"]
            mr = r.get("multiresolution") or {}
            car = mr.get("evaluation_carried") or {}
            flipped = ""
            lm = landmark_truth(args.data, cls, tmp)
            if lm:
                a, s = lm
                etext, _, _ = run([args.isoscope, "evaluate", mx, my, "--map", out,
                                   "--gt", f"{a},{a}", "--flip", s, "--json", "--quiet"])
                flipped = json.loads(etext)["flipped"]
            st = dict((k, v) for k, v in r["stages"])
            row = {
                "x": x, "y": y, "vertices": r["vertices_x"],
                "error": round(ev["mean_error"], 4),
                "within_0.25": round(ev["within_quarter"], 4),
                "carried_error": round(car.get("mean_error", float("nan")), 4),
                "carried_within_0.25": round(car.get("within_quarter", float("nan")), 4),
                "flipped": flipped,
                "seconds": round(secs, 1),
                "analysis_seconds": round(sum(v for k, v in st.items() if not k.startswith("load")), 1),
                "peak_mb": round(mb),
            }
            rows.append(row)
            print("\t".join(str(v) for v in row.values()), flush=True)
    if args.output:
        with open(args.output, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
            w.writeheader()
            w.writerows(rows)
    n = len(rows)
    mean = lambda k: sum(r[k] for r in rows) / n
    print(f"pairs {n}: error {mean('error'):.4f} ({100 * mean('within_0.25'):.1f} % ≤ 0.25), "
          f"carried up {mean('carried_error'):.4f} ({100 * mean('carried_within_0.25'):.1f} %), "
          f"flips {sum(1 for r in rows if r['flipped'] is True)}, "
          f"{sorted(r['seconds'] for r in rows)[n // 2]:.1f} s median, "
          f"{max(r['peak_mb'] for r in rows)} MB peak")


if __name__ == "__main__":
    sys.exit(main())
