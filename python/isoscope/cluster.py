"""Dataset-scale runs on Ray: a benchmark's pair list, or a collection's distance matrices and
spectra, as Ray tasks — on this machine, on an existing Ray cluster, or under Slurm.

One task per shape computes its D_g and spectrum into a cache folder every worker sees (keys of
mesh content, options and code version; written to a temporary file, then renamed), and one task
per pair (and per symmetry map) reads its two shapes' cached matrices, after their shape tasks.
Each task runs the same Rust units as ``isoscope benchmark``, on ``cpus_per_task`` threads, so
the rows, ``pairs.csv``, ``summary.json``, the plots and the report are the CLI's. The driver
appends each row as its task finishes: a rerun skips what is done, a failed or killed task loses
only itself (Ray retries a task whose worker died, ``max_retries`` times), and a pair whose mesh
is broken is listed in the summary's ``failed`` while the others run.

>>> from isoscope import cluster
>>> summary = cluster.benchmark("faust/test_pairs.txt", output="out")   # a local Ray
>>> summary["all"]["mean_counted"], summary["failed"]

Needs ``ray`` (``pip install "isoscope[cluster]"``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Union

from . import _isoscope

PathLike = Union[str, os.PathLike]

__all__ = ["benchmark", "distances"]


def _ray():
    try:
        import ray  # noqa: PLC0415 (an optional dependency)
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            'isoscope.cluster needs Ray: pip install "isoscope[cluster]" (or pip install ray)'
        ) from e
    return ray


def _connect(ray, address: Optional[str], num_cpus: Optional[int]) -> None:
    """Joins the Ray cluster at ``address``, or starts a local one (``num_cpus`` of this
    machine's cores, all by default); an already initialised Ray is used as it is."""
    if ray.is_initialized():
        return
    if address is None:
        ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)


def _cause(e: BaseException) -> str:
    """The message of the error a task raised (Ray wraps it with the remote traceback)."""
    cause = getattr(e, "cause", None)
    if isinstance(cause, BaseException):
        return str(cause)
    return str(e).strip().splitlines()[-1] if str(e).strip() else type(e).__name__


# The tasks: plain functions made remote with the run's resources (see _remote).


def _shape_task(job: str, name: str, threads: int) -> Dict[str, Optional[float]]:
    return _isoscope.benchmark_shape(job, name, threads=threads)


def _pair_task(job: str, a: str, b: str, threads: int, *shapes: Any) -> str:
    # `shapes`: the two shape tasks' results; Ray runs this task after both, and fails it with
    # their error when one failed.
    return _isoscope.benchmark_pair(job, a, b, threads=threads)


def _symmetry_task(job: str, a: str, threads: int, *shapes: Any) -> str:
    return _isoscope.benchmark_symmetry(job, a, threads=threads)


def _mesh_task(path: str, cache: str, k: int, threads: int) -> Dict[str, Any]:
    return _isoscope.cache_mesh(path, cache, k, threads=threads)


def _remote(ray, f: Callable, cpus: int, retries: int):
    return ray.remote(num_cpus=cpus, max_retries=retries)(f)


def benchmark(
    pairs: PathLike,
    data: Optional[PathLike] = None,
    output: Optional[PathLike] = None,
    address: Optional[str] = None,
    symmetry: bool = False,
    *,
    gt: str = "vts",
    half: str = "all",
    k: int = 20,
    options: Optional[dict] = None,
    cache: Optional[PathLike] = None,
    report: Optional[PathLike] = None,
    cpus_per_task: int = 1,
    max_retries: int = 3,
    num_cpus: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
) -> dict:
    """Runs a BCICP-style pair list as ``isoscope benchmark`` does, as Ray tasks.

    ``pairs``, ``data``, ``output``, ``symmetry``, ``gt``, ``half``, ``k``, ``cache`` and
    ``report`` are the CLI's arguments (``options``: the ``--config`` dict); every path must be
    one the workers see (a shared file system on a cluster). ``address``: a Ray cluster
    (``"auto"``, ``"ray://host:10001"``), None for a local Ray of ``num_cpus`` cores (all by
    default) unless Ray is already initialised. Each task takes ``cpus_per_task`` of Ray's CPUs
    and runs the Rust code on as many threads. ``progress(done, total)`` is called as tasks
    finish. Returns the summary (``summary.json``); failed pairs are in its ``failed`` list
    (and logged), not raised.
    """
    if output is None:
        raise ValueError("benchmark: output=DIR is required")
    if cpus_per_task < 1:
        raise ValueError(f"cpus_per_task={cpus_per_task}: at least 1")
    run = _isoscope.BenchmarkRun(
        str(pairs),
        str(output),
        data=None if data is None else str(data),
        cache=None if cache is None else str(cache),
        gt=gt,
        half=half,
        symmetry=symmetry,
        k=k,
        options=None if options is None else json.dumps(options),
    )
    ray = _ray()
    _connect(ray, address, num_cpus)
    job = run.job
    shape_task = _remote(ray, _shape_task, cpus_per_task, max_retries)
    pair_task = _remote(ray, _pair_task, cpus_per_task, max_retries)
    symmetry_task = _remote(ray, _symmetry_task, cpus_per_task, max_retries)

    shapes = {name: shape_task.remote(job, name, cpus_per_task) for name in run.shapes}
    units: Dict[Any, tuple] = {}
    for a, b in run.pairs_todo:
        ref = pair_task.remote(job, a, b, cpus_per_task, shapes[a], shapes[b])
        units[ref] = ("pair", a, b)
    for a in run.symmetry_todo:
        units[symmetry_task.remote(job, a, cpus_per_task, shapes[a])] = ("symmetry", a)

    total, done = len(units), 0
    t_maps = time.monotonic()
    pending = list(units)
    while pending:
        finished, pending = ray.wait(pending, num_returns=1)
        for ref in finished:
            unit = units[ref]
            try:
                line = ray.get(ref)
            except Exception as e:  # the task's error, or its shape's: the run goes on
                if unit[0] == "pair":
                    run.record_pair_failure(unit[1], unit[2], _cause(e))
                else:
                    run.record_symmetry_failure(unit[1], _cause(e))
            else:
                if unit[0] == "pair":
                    run.record_pair(line)
                else:
                    run.record_symmetry(line)
            done += 1
            if progress is not None:
                progress(done, total)
    maps = time.monotonic() - t_maps
    seconds = {"distances": 0.0, "spectra": 0.0}
    for ref in shapes.values():
        try:
            t = ray.get(ref)
        except Exception:  # already recorded as its pairs' failure
            continue
        seconds["distances"] += t["distances"] or 0.0
        seconds["spectra"] += t["spectrum"] or 0.0
    jobs = max(1, int(ray.cluster_resources().get("CPU", 1)) // cpus_per_task)
    summary = run.finish(
        report=None if report is None else str(report),
        jobs=jobs,
        distances=seconds["distances"],
        spectra=seconds["spectra"],
        maps=maps,
    )
    return json.loads(summary)


def distances(
    meshes: Iterable[PathLike],
    cache: PathLike,
    k: int = 20,
    address: Optional[str] = None,
    *,
    cpus_per_task: int = 1,
    max_retries: int = 3,
    num_cpus: Optional[int] = None,
) -> Dict[str, dict]:
    """The all-pairs geodesic distance matrix (``.npy``) and top-``k`` spectrum (``.npz``) of
    every mesh file, one Ray task each, written once into ``cache`` (a folder every worker sees)
    under keys of the mesh's content and the code's version: a rerun reads them back.

    Returns, per mesh path, ``{"distances": path, "spectrum": path, "vertices": n,
    "seconds_distances": s or None, "seconds_spectrum": s or None}`` (None: it was cached), or
    ``{"error": message}`` for a mesh that failed (the others still run).
    """
    ray = _ray()
    paths = [str(Path(m)) for m in meshes]
    Path(cache).mkdir(parents=True, exist_ok=True)
    _connect(ray, address, num_cpus)
    task = _remote(ray, _mesh_task, cpus_per_task, max_retries)
    refs = {task.remote(p, str(cache), k, cpus_per_task): p for p in paths}
    out: Dict[str, dict] = {}
    pending: List[Any] = list(refs)
    while pending:
        finished, pending = ray.wait(pending, num_returns=1)
        for ref in finished:
            try:
                out[refs[ref]] = ray.get(ref)
            except Exception as e:
                out[refs[ref]] = {"error": _cause(e)}
    return {p: out[p] for p in paths}


def _table(summary: dict) -> str:
    """The summary's main table, as `isoscope benchmark` prints it (Markdown)."""
    lines = [
        "| | maps | mean error (flips counted) | ≤ 0.25 | flips | mean error (flips forgiven) "
        "| ≤ 0.25 | s / pair (median) | C_XY |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def line(name: str, a: dict) -> None:
        lines.append(
            f"| {name} | {a['maps']} | {a['mean_counted']:.4f} | {100 * a['within_counted']:.1f} % "
            f"| {a['flips']} | {a['mean_forgiven']:.4f} | {100 * a['within_forgiven']:.1f} % "
            f"| {a['seconds_median']:.2f} | {a['c_xy']:.3f} |"
        )

    line("all", summary["all"])
    for h, a in summary["halves"].items():
        line(f"{h} half", a)
    for c, a in summary["classes"].items():
        line(c, a)
    return "\n".join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    """``python -m isoscope.cluster benchmark PAIRS -o OUT …`` (what ``isoscope benchmark
    --cluster`` runs) and ``python -m isoscope.cluster distances MESH… --cache DIR``."""
    import argparse  # noqa: PLC0415

    p = argparse.ArgumentParser(prog="python -m isoscope.cluster", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("benchmark", help="a pair list, as isoscope benchmark")
    b.add_argument("pairs")
    b.add_argument("-o", "--output", required=True)
    b.add_argument("--data")
    b.add_argument("--gt", default="vts", choices=["vts", "identity"])
    b.add_argument("--symmetry", action="store_true")
    b.add_argument("--half", default="all", choices=["all", "tuning", "report"])
    b.add_argument("-k", type=int, default=20)
    b.add_argument("--config", help="options as JSON (a file), as isoscope benchmark --config")
    b.add_argument("--cache")
    b.add_argument("--report")
    d = sub.add_parser("distances", help="D_g and spectra of mesh files into a cache folder")
    d.add_argument("meshes", nargs="+")
    d.add_argument("--cache", required=True)
    d.add_argument("-k", type=int, default=20)
    for a in (b, d):
        a.add_argument("--address", help="a Ray cluster (default: a local Ray)")
        a.add_argument("--cpus-per-task", type=int, default=1)
        a.add_argument("--json", action="store_true", help="print the result as JSON")
    args = p.parse_args(argv)
    try:
        if args.command == "distances":
            out = distances(args.meshes, cache=args.cache, k=args.k, address=args.address,
                            cpus_per_task=args.cpus_per_task)
            print(json.dumps(out, indent=2) if args.json else
                  "\n".join(f"{m}: {r.get('error') or r['distances']}" for m, r in out.items()))
            return 1 if any("error" in r for r in out.values()) else 0
        options = None
        if args.config:
            with open(args.config) as f:
                options = json.load(f)
        s = benchmark(args.pairs, data=args.data, output=args.output, address=args.address,
                      symmetry=args.symmetry, gt=args.gt, half=args.half, k=args.k,
                      options=options, cache=args.cache, report=args.report,
                      cpus_per_task=args.cpus_per_task)
    except (ValueError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(s, indent=2))
    else:
        print(f"{args.pairs}: {s['computed_now']} computed now, {s['reused']} reused, "
              f"{s['seconds']:.1f} s")
        print(_table(s))
    for f in s["failed"]:
        print(f"failed: {f['what']}: {f['error']}", file=sys.stderr)
    return 1 if s["failed"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
