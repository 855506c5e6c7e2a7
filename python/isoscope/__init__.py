"""isoscope: all-pairs geodesic distances, spectra, symmetry maps and correspondences of
triangle meshes, computed in Rust (the same pipeline as the ``isoscope`` command line).

Arrays go in and out as numpy arrays; long calls release the GIL, stop on Ctrl-C and can
report progress to a callback ``progress(stage, done, total)``.

>>> import isoscope
>>> x = isoscope.load("builtin:creature:24")
>>> D = isoscope.distances(x, backend="fmm")      # (n, n) float32, kept with the mesh
>>> values, vectors = isoscope.spectrum(x, k=20)
>>> s = isoscope.symmetry(x)                      # s.partner: (n,) int64
"""

from ._isoscope import (
    Correspondence,
    Evaluation,
    Mesh,
    Symmetry,
    __version__,
    correspond,
    default_options,
    distances,
    evaluate,
    load,
    spectrum,
    symmetry,
)

__all__ = [
    "Correspondence",
    "Evaluation",
    "Mesh",
    "Symmetry",
    "__version__",
    "correspond",
    "default_options",
    "distances",
    "evaluate",
    "load",
    "spectrum",
    "symmetry",
]
