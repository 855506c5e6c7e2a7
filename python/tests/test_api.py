"""The Python API on built-in shapes: meshes in and out, distances, spectra, the analyses,
bad input as exceptions."""

import numpy as np
import pytest

import isoscope


@pytest.fixture(scope="module")
def creature():
    return isoscope.load("builtin:creature:24")


def test_mesh_from_arrays_of_any_dtype_round_trips(creature):
    v, f = creature.vertices, creature.faces
    assert v.shape == (len(creature), 3) and v.dtype == np.float64
    assert f.shape[1] == 3 and f.dtype == np.int64
    for vd, fd in [(np.float32, np.int32), (np.float64, np.uint32), (np.float16, np.int16)]:
        m = isoscope.Mesh(v.astype(vd), f.astype(fd), name="copy")
        assert len(m) == len(creature)
        np.testing.assert_array_equal(m.faces, f)
    tetra = isoscope.Mesh(np.eye(4, 3, -1, dtype=np.int8), [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert len(tetra) == 4 and tetra.area > 0
    m = isoscope.Mesh(v, f)
    assert m.area == pytest.approx(creature.area)
    np.testing.assert_array_equal(m.vertices, v)


@pytest.mark.parametrize(
    "vertices, faces, message",
    [
        (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), [[0, 1, 2]], "vertex 2 has a non-finite"),
        (np.eye(3), [[0, 1, 3]], "face 0 refers to vertex 3, out of range"),
        (np.eye(3), [[0, 1, -1]], "face 0 refers to vertex -1"),
        (np.eye(3), [[0.0, 1.0, 2.0]], "integer vertex ids expected"),
        (np.zeros((3, 2)), [[0, 1, 2]], "expected (n, 3)"),
        (np.eye(3), [[0, 1, 2, 0]], "expected (m, 3)"),
        (np.eye(3), [[0, 0, 1]], "no valid triangle"),
    ],
)
def test_bad_arrays_raise_value_error(vertices, faces, message):
    with pytest.raises(ValueError, match=None) as e:
        isoscope.Mesh(np.asarray(vertices), np.asarray(faces))
    assert message in str(e.value)


def test_files_raise_os_error_or_value_error_with_the_line(tmp_path):
    with pytest.raises(OSError, match="missing.off"):
        isoscope.load(tmp_path / "missing.off")
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    with pytest.raises(ValueError) as e:
        isoscope.load(bad)
    assert "bad.off:6: face 0: vertex index 7 out of range" in str(e.value)


def test_all_pairs_are_symmetric_cached_and_read_only(creature):
    d = isoscope.distances(creature, backend="fmm")
    n = len(creature)
    assert d.shape == (n, n) and d.dtype == np.float32
    np.testing.assert_array_equal(d, d.T)
    assert np.all(np.diag(d) == 0) and np.all(np.isfinite(d))
    assert not d.flags.writeable
    with pytest.raises(ValueError):
        d[0, 1] = 0
    again = isoscope.distances(creature, backend="auto")
    assert np.shares_memory(d, again)


def test_rows_from_sources_match_the_all_pairs_matrix(creature):
    d = isoscope.distances(creature, backend="fmm")
    ids = np.array([5, 0, 77], dtype=np.int32)
    rows = isoscope.distances(creature, sources=ids, backend="fmm")
    assert rows.shape == (3, len(creature)) and rows.flags.writeable
    # Rows marched alone against the symmetric reuse (each pair from the march of whichever
    # vertex comes first in the sweep): the same geodesics to fast marching's accuracy.
    rel = np.abs(rows - d[ids]) / np.maximum(d[ids], 1e-6)
    assert rel.mean() < 0.005 and rel.max() < 0.05
    fps = isoscope.distances(creature, sources=4, backend="dijkstra")
    assert fps.shape == (4, len(creature))
    assert np.all(fps >= d[np.argmin(fps, axis=1)] - 1e-5)  # Dijkstra is biased upward
    with pytest.raises(ValueError, match="entry 1 is 999999, out of range"):
        isoscope.distances(creature, sources=[0, 999999])
    with pytest.raises(ValueError, match="at least one"):
        isoscope.distances(creature, sources=0)
    with pytest.raises(ValueError, match="backend \"warp\""):
        isoscope.distances(creature, backend="warp")


def test_spectrum_from_the_mesh_equals_the_spectrum_of_its_matrix(creature):
    vals, vecs = isoscope.spectrum(creature, k=8)
    assert vals.shape == (8,) and vecs.shape == (len(creature), 8)
    assert np.all(np.diff(np.abs(vals)) <= 1e-9)
    d = isoscope.distances(creature, backend="fmm")
    vals2, vecs2 = isoscope.spectrum(np.array(d), k=8)
    np.testing.assert_allclose(vals, vals2, rtol=1e-9)
    np.testing.assert_allclose(np.abs(vecs.T @ vecs2), np.eye(8), atol=1e-6)
    # D φ = λ φ.
    np.testing.assert_allclose(d.astype(np.float64) @ vecs, vecs * vals, atol=1e-6 * vals[0])
    lv, _ = isoscope.spectrum(creature, k=4, landmarks=80)
    np.testing.assert_allclose(lv, vals[:4], rtol=0.05)
    with pytest.raises(ValueError, match="a 464×3 matrix"):
        isoscope.spectrum(np.zeros((len(creature), 3), dtype=np.float32))
    with pytest.raises(ValueError, match="between 1 and 464"):
        isoscope.spectrum(creature, k=0)


def test_symmetry_of_the_creature_is_an_involution_that_reverses_left_and_right(creature):
    s = isoscope.symmetry(creature)
    n = len(creature)
    assert s.partner.shape == (n,) and s.partner.dtype == np.int64
    assert np.mean(s.partner[s.partner] == np.arange(n)) > 0.9
    v = creature.vertices
    # The creature is symmetric about x = 0: partners mirror x and keep y and z.
    assert np.median(np.abs(v[s.partner, 0] + v[:, 0])) < 0.02 * np.ptp(v[:, 0])
    assert np.median(np.abs(v[s.partner, 1:] - v[:, 1:])) < 0.02 * np.ptp(v[:, 2])
    assert s.measure.shape == (n,) and s.epsilon >= 0


def test_correspondence_of_two_poses_is_evaluated_with_flips_counted_and_forgiven(creature):
    bent = isoscope.load("builtin:creature:24:1.0")
    seen = []
    c = isoscope.correspond(creature, bent, progress=lambda *a: seen.append(a))
    n = len(creature)
    assert c.map.shape == (n,) and c.map.dtype == np.int64
    ids = np.arange(n)
    s = isoscope.symmetry(bent)
    e = isoscope.evaluate(bent, c.map, ids, ids, flip_y=s.partner[ids])
    assert e.mean_counted < 0.05 and e.within_counted > 0.95
    assert e.mean_forgiven <= e.mean_counted + 1e-12
    assert e.curve.shape == (26, 2) and e.per_point.shape == (n,)
    e2 = isoscope.evaluate(bent, c.map, ids, ids)
    assert e2.mean_forgiven is None and e2.mean_counted == e.mean_counted
    with pytest.raises(ValueError, match="truth_y: entry 0 is -1"):
        isoscope.evaluate(bent, c.map, ids[:2], [-1, 0])
    with pytest.raises(ValueError, match="3 points and 2 entries"):
        isoscope.evaluate(bent, c.map, ids[:3], ids[:2])
    with pytest.raises(ValueError, match="map: entry"):
        isoscope.evaluate(bent, np.full(n, n + 5), ids, ids)
    assert all(isinstance(a[0], str) for a in seen)


def test_given_distances_are_used_in_place_of_the_meshes_own():
    x = isoscope.load("builtin:creature:24")
    d = np.array(isoscope.distances(x, backend="fmm"))
    s1 = isoscope.symmetry(x)
    s2 = isoscope.symmetry(x, distances=d)
    np.testing.assert_array_equal(s1.partner, s2.partner)
    with pytest.raises(ValueError, match="distances: a"):
        isoscope.symmetry(x, distances=d[:-1])


def test_threads_and_progress(creature):
    calls = []
    d = isoscope.distances(
        creature, sources=np.arange(50), threads=1, progress=lambda *a: calls.append(a)
    )
    assert d.shape == (50, len(creature))
    with pytest.raises(ValueError, match="threads=0"):
        isoscope.distances(creature, threads=0)

    def boom(stage, done, total):
        raise RuntimeError("from the callback")

    big = isoscope.load("builtin:creature:80")
    with pytest.raises(RuntimeError, match="from the callback"):
        isoscope.distances(big, backend="fmm", progress=boom)


def test_options_are_the_clis_json_and_unknown_fields_are_refused(creature):
    d = isoscope.default_options()
    assert d["correspond"]["k0"] == 10 and "distances" not in d["symmetry"]
    s = isoscope.symmetry(creature, options={"partial_search": None, "finalists": 2})
    assert s.partner.shape == (len(creature),)
    with pytest.raises(ValueError, match="unknown field `anchors`"):
        isoscope.correspond(creature, creature, options={"anchors": 3})


def test_large_shapes_are_analysed_on_decimations_and_mapped_on_every_vertex():
    # 10,300 vertices: above the default multiresolution size (6000), so the map is found on
    # decimations and lifted; the evaluation reads distance rows of the truth points only.
    x = isoscope.load("builtin:creature:110")
    y = isoscope.load("builtin:creature:110:0.5")
    assert isoscope.default_options()["correspond"]["multiresolution"]["above"] == 6000
    c = isoscope.correspond(x, y)
    assert c.map.shape == (len(x),)
    ids = np.arange(len(x))
    e = isoscope.evaluate(y, c.map, ids, ids)
    assert e.mean_counted < 0.02 and e.within_counted == 1.0
    stages = [name for name, _ in c.stages]
    assert "lift" in stages and "anchor rows" in stages
    s = isoscope.symmetry(x, options={"multiresolution": {"vertices": 3000}})
    assert s.partner.shape == (len(x),)
    # A matrix for such a mesh would not be read: refused, naming the option that reads it.
    d = np.zeros((len(x), len(x)), dtype=np.float32)
    with pytest.raises(ValueError, match="multiresolution"):
        isoscope.symmetry(x, distances=d)
