"""isoscope.cluster on a local Ray of 2 CPUs: the same rows and summary as `isoscope benchmark`,
a killed task that loses only itself and is redone by a rerun, a broken mesh that fails only its
pair, and a collection's matrices and spectra cached once."""

import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import isoscope

try:
    import ray
except ImportError:  # pragma: no cover - CI installs it with the test extras
    if os.environ.get("CI"):
        raise
    pytest.skip("ray is not installed (pip install 'isoscope[cluster]')", allow_module_level=True)

from isoscope import cluster

POSES = [0.0, 0.3, 0.6, 1.0]
PAIRS = [("crit0", "crit1"), ("crit0", "crit2"), ("crit1", "crit3"), ("crit2", "crit3")]


def write_off(path, mesh):
    v, f = mesh.vertices, mesh.faces
    with open(path, "w") as out:
        out.write(f"OFF\n{len(v)} {len(f)} 0\n")
        out.writelines(f"{float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in v)
        out.writelines(f"3 {a} {b} {c}\n" for a, b, c in f)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """Four poses of the creature (one numbering: identity truth) and a mesh that does not
    parse, with a list that pairs it once."""
    d = tmp_path_factory.mktemp("data")
    for i, pose in enumerate(POSES):
        write_off(d / f"crit{i}.off", isoscope.load(f"builtin:creature:24:{pose}"))
    (d / "broken.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    lines = [f"{a}\t{b}\n" for a, b in PAIRS] + ["crit0\tbroken\n"]
    (d / "pairs.txt").write_text("".join(lines))
    return d


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def cli_run(cli, data, tmp_path_factory):
    """`isoscope benchmark` on the list: its summary and its rows."""
    out = tmp_path_factory.mktemp("cli")
    o = subprocess.run(
        [cli, "benchmark", str(data / "pairs.txt"), "--gt", "identity", "-q", "--json",
         "-o", str(out)],
        capture_output=True, text=True,
    )
    assert o.returncode == 1, o.stderr  # the broken mesh's pair failed, the others ran
    return json.loads(o.stdout), rows(out / "pairs.csv")


def rows(path):
    """pairs.csv as {(a, b): row without its wall time}."""
    with open(path) as f:
        return {(r["a"], r["b"]): {k: v for k, v in r.items() if k != "seconds"}
                for r in csv.DictReader(f)}


def comparable(summary):
    """A summary without its timings."""
    s = json.loads(json.dumps(summary))
    s.pop("seconds")
    s.pop("pairs_file")
    for agg in [s["all"], *s["classes"].values(), *s["halves"].values()]:
        agg.pop("seconds_median")
    for f in s["failed"]:
        f["error"] = "broken.off" in f["error"]
    return s


def test_the_same_rows_and_summary_as_the_cli(local_ray, data, cli_run, tmp_path):
    cli_summary, cli_rows = cli_run
    out = tmp_path / "out"
    seen = []
    s = cluster.benchmark(data / "pairs.txt", output=out, gt="identity",
                          report=tmp_path / "report.html",
                          progress=lambda done, total: seen.append((done, total)))
    assert rows(out / "pairs.csv") == cli_rows
    assert len(cli_rows) == len(PAIRS)
    assert comparable(s) == comparable(cli_summary)
    assert s["computed_now"] == len(PAIRS) and s["reused"] == 0
    assert [f["what"] for f in s["failed"]] == ["crit0 → broken"]
    assert "broken.off" in s["failed"][0]["error"], s["failed"]
    assert json.loads((out / "summary.json").read_text())["all"] == s["all"]
    for f in ["curves.svg", "curves.png", "classes.png", "class_curves.svg"]:
        assert (out / f).is_file(), f
    assert "crit2" in (tmp_path / "report.html").read_text()
    assert seen[-1] == (len(PAIRS) + 1, len(PAIRS) + 1)
    # Matrices, spectra and ZoomOut's Laplace–Beltrami bases cached once, keyed by content: a
    # rerun computes nothing.
    names = sorted(p.name for p in (out / "cache").iterdir())
    matrices = [n for n in names if n.endswith(".npy")]
    bases = [n for n in names if n.endswith(".npz") and "-lb" in n]
    spectra = [n for n in names if n.endswith(".npz") and "-lb" not in n]
    assert len(matrices) == 4 and len(spectra) == 4 and len(bases) == 4, names
    again = cluster.benchmark(data / "pairs.txt", output=out, gt="identity")
    assert again["computed_now"] == 0 and again["reused"] == len(PAIRS)
    assert again["all"] == s["all"]


def worker_pids(title):
    """Processes whose command line (Ray's process title) names `title`."""
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                if title in (p / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(p.name))
            except OSError:
                continue
    return pids


def test_a_killed_task_loses_only_itself_and_a_rerun_redoes_it(local_ray, data, cli_run,
                                                                tmp_path):
    _, cli_rows = cli_run
    out = tmp_path / "out"
    killed = []

    def kill_one_pair_task():
        deadline = time.monotonic() + 120
        while not killed and time.monotonic() < deadline:
            for pid in worker_pids("ray::_pair_task"):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.005)

    # The good pairs only: the broken mesh's pair task is ready as soon as crit0's shape is,
    # so the killer could otherwise catch that one (which fails anyway) and lose nothing.
    good = tmp_path / "good.txt"
    good.write_text("".join(f"{a}\t{b}\n" for a, b in PAIRS))
    killer = threading.Thread(target=kill_one_pair_task)
    killer.start()
    first = cluster.benchmark(good, data=data, output=out, gt="identity", max_retries=0)
    killer.join()
    assert killed, "no pair task was seen running"
    lost = [f["what"] for f in first["failed"]]
    assert len(lost) == 1, first["failed"]
    assert first["computed_now"] == len(PAIRS) - 1
    assert len(rows(out / "pairs.csv")) == len(PAIRS) - 1
    # The rerun computes only the lost pair; every row is the CLI's.
    second = cluster.benchmark(good, data=data, output=out, gt="identity")
    assert second["computed_now"] == 1 and second["reused"] == len(PAIRS) - 1, second
    assert rows(out / "pairs.csv") == cli_rows


def test_a_collections_matrices_and_spectra_are_cached_once(local_ray, data, tmp_path):
    meshes = [data / f"crit{i}.off" for i in range(2)] + [data / "broken.off"]
    got = cluster.distances(meshes, cache=tmp_path / "cache", k=8)
    assert "error" in got[str(data / "broken.off")]
    for m in meshes[:2]:
        r = got[str(m)]
        assert r["seconds_distances"] is not None
        d = np.load(r["distances"])
        mesh = isoscope.load(m)
        assert d.shape == (len(mesh), len(mesh))
        np.testing.assert_array_equal(d, isoscope.distances(mesh, backend="fmm"))
        with np.load(r["spectrum"]) as z:
            values, vectors = isoscope.spectrum(mesh, k=8)
            np.testing.assert_allclose(z["values"], values, rtol=1e-9)
            assert z["vectors"].shape == (len(mesh), 8)
    again = cluster.distances(meshes[:2], cache=tmp_path / "cache", k=8)
    assert all(r["seconds_distances"] is None and r["seconds_spectrum"] is None
               for r in again.values())


def test_the_cli_runs_the_same_list_on_ray(cli, data, cli_run, tmp_path):
    # `isoscope benchmark --cluster local` hands the run to this package's Ray driver.
    _, cli_rows = cli_run
    out = tmp_path / "out"
    env = dict(os.environ, ISOSCOPE_PYTHON=sys.executable)
    o = subprocess.run(
        [cli, "benchmark", str(data / "pairs.txt"), "--gt", "identity", "--json",
         "--cluster", "local", "-o", str(out)],
        capture_output=True, text=True, env=env,
    )
    assert o.returncode == 1, o.stderr  # the broken pair, as without --cluster
    assert "crit0 → broken" in o.stderr
    s = json.loads(o.stdout)
    assert s["computed_now"] == len(PAIRS)
    assert rows(out / "pairs.csv") == cli_rows
