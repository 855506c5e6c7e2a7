"""The package gives the CLI's results for the same inputs: distance matrices byte for byte, and
the same correspondence and symmetry maps."""

import subprocess

import numpy as np

import isoscope


def run(cli, *args):
    subprocess.run([cli, "--quiet", *map(str, args)], check=True, capture_output=True)


def test_distances_are_byte_identical_to_the_cli(cli, tmp_path):
    out = tmp_path / "d.npy"
    run(cli, "distances", "builtin:creature:30", "-o", out)
    ours = isoscope.distances(isoscope.load("builtin:creature:30"), backend="fmm")
    theirs = np.load(out)
    assert theirs.dtype == np.float32 and theirs.shape == ours.shape
    assert theirs.tobytes() == ours.tobytes()


def test_correspondence_and_symmetry_maps_are_the_clis(cli, tmp_path):
    x, y = "builtin:creature:26", "builtin:creature:26:0.7"
    run(cli, "correspond", x, y, "-o", tmp_path / "map.txt")
    run(cli, "symmetry", x, "-o", tmp_path / "s.ply", "--partners", tmp_path / "s.txt")
    mx, my = isoscope.load(x), isoscope.load(y)
    c = isoscope.correspond(mx, my)
    np.testing.assert_array_equal(c.map, np.loadtxt(tmp_path / "map.txt", dtype=np.int64))
    s = isoscope.symmetry(mx)
    np.testing.assert_array_equal(s.partner, np.loadtxt(tmp_path / "s.txt", dtype=np.int64))
