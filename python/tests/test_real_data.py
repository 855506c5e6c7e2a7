"""The package on a real BCICP pair from ../shared/data (skipped when absent, required with
ISOSCOPE_REQUIRE_DATA=1): a FAUST correspondence evaluated against the .vts truth, and the same
map as the CLI's."""

import subprocess

import numpy as np

import isoscope
from conftest import data_dir


def vts(path):
    """A BCICP .vts list as 0-based vertex ids."""
    return np.loadtxt(path, dtype=np.int64).reshape(-1) - 1


def test_a_faust_pair_maps_within_the_benchmark_error_as_the_cli_maps_it(cli, tmp_path):
    d = data_dir("bcicp5k/faust")
    x = isoscope.load(d / "tr_reg_000.off")
    y = isoscope.load(d / "tr_reg_001.off")
    c = isoscope.correspond(x, y)
    e = isoscope.evaluate(
        y,
        c.map,
        vts(d / "corres" / "tr_reg_000.vts"),
        vts(d / "corres" / "tr_reg_001.vts"),
        flip_y=vts(d / "corres" / "tr_reg_001.sym.vts"),
    )
    assert e.mean_counted < 0.06, e
    assert e.mean_forgiven <= e.mean_counted
    assert e.within_counted > 0.9
    out = tmp_path / "map.txt"
    subprocess.run(
        [cli, "--quiet", "correspond", d / "tr_reg_000.off", d / "tr_reg_001.off", "-o", out],
        check=True,
        capture_output=True,
    )
    np.testing.assert_array_equal(c.map, np.loadtxt(out, dtype=np.int64))
