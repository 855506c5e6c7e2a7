"""Type stubs of the isoscope extension module."""

from os import PathLike
from typing import Callable, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Progress = Callable[[str, int, int], object]
"""A progress callback: (stage name, steps done, steps in the stage or 0)."""

Ids = Union[npt.ArrayLike, Sequence[int]]

Path = Union[str, PathLike[str]]
"""A file or folder path."""

class Mesh:
    """A triangle mesh, validated and repaired as a file would be; distances and spectrum are
    computed on first need and kept with it."""

    def __init__(
        self,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        name: Optional[str] = None,
        fix_orientation: bool = False,
        largest_component: bool = False,
    ) -> None:
        """A mesh from (n, 3) positions and (m, 3) 0-based vertex ids (any real / integer
        dtype). Raises ValueError for non-finite coordinates, ids out of range, or a mesh the
        repair refuses."""
    @property
    def vertices(self) -> npt.NDArray[np.float64]:
        """Vertex positions, (n, 3) float64 (a copy)."""
    @property
    def faces(self) -> npt.NDArray[np.int64]:
        """Triangles, (m, 3) int64 (a copy)."""
    @property
    def area(self) -> float:
        """Total surface area."""
    @property
    def name(self) -> str:
        """The name used in messages (the path of a loaded mesh)."""
    def __len__(self) -> int:
        """Number of vertices."""

class Symmetry:
    """An intrinsic self-symmetry map."""

    partner: npt.NDArray[np.int64]
    """partner[p]: the vertex symmetric to p, (n,)."""
    measure: npt.NDArray[np.float64]
    """The paper's per-vertex symmetry measure, (n,)."""
    epsilon: float
    """The 95th percentile of the measure."""
    distortion: float
    """Geodesic distortion of the map on a sample, relative to the mean distance."""
    signs: npt.NDArray[np.float64]
    """The sign of each eigenvector under the symmetry."""

class Correspondence:
    """A vertex map X → Y and its measures."""

    map: npt.NDArray[np.int64]
    """map[p]: the vertex of Y matched to vertex p of X, (n_x,)."""
    c_xy: float
    """The paper's C_XY (higher: more alike)."""
    distortion: float
    """Geodesic distortion on a sample, relative to the mean distance of X."""
    stability: npt.NDArray[np.float64]
    """Per vertex of X: low where the map is stable, (n_x,)."""
    signs: npt.NDArray[np.float64]
    """The sign of each of Y's first eigenvectors relative to X's under the map."""
    mirrored_patches: int
    """Patches of X whose mirrored images were repaired."""
    stages: list[Tuple[str, float]]
    """Wall seconds of each step."""

class Evaluation:
    """A map's geodesic errors (÷ √area Y), flips counted and, given the mirrored truth, forgiven."""

    mean_counted: float
    within_counted: float
    """Share of points within 0.25, flips counted."""
    mean_forgiven: Optional[float]
    within_forgiven: Optional[float]
    flipped: Optional[bool]
    """Whether the map is closer to the mirrored truth (None without flip_y)."""
    per_point: npt.NDArray[np.float64]
    """Per point, flips counted."""
    curve: npt.NDArray[np.float64]
    """(26, 2): threshold 0, 0.01, …, 0.25 and the share of points within it (flips counted)."""

def load(
    path: Union[str, PathLike[str]],
    fix_orientation: bool = False,
    largest_component: bool = False,
) -> Mesh:
    """Reads .off, .obj, .ply, .gltf or .glb (or `builtin:NAME[:RES[:POSE]]`). Raises OSError
    for a file that cannot be read, ValueError for one that is malformed (line and element named)."""

def distances(
    mesh: Mesh,
    sources: Union[None, int, Ids] = None,
    backend: str = "auto",
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> npt.NDArray[np.float32]:
    """Geodesic distances, (rows, n) float32. sources: None (all pairs), an int K (K geodesic
    farthest points from vertex 0) or vertex ids. backend: "fmm" (fast marching, the default of
    "auto" without a hardware GPU), "fim", "dijkstra", "gpu" or "auto". All pairs on fmm are the
    mesh's own cached matrix, returned read-only without a copy; other requests return a new array."""

def spectrum(
    x: Union[Mesh, npt.ArrayLike],
    k: int = 20,
    landmarks: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """The top-k eigenpairs of the raw D_g by |λ| (descending): values (k,), vectors (n, k).
    x: a Mesh (its all-pairs distances, or Nyström from `landmarks` farthest-point rows) or a
    square distance matrix."""

def default_options() -> dict:
    """The default options of `symmetry` and `correspond`, as {"symmetry": {...}, "correspond":
    {...}}; pass any subset of one as `options=` (the JSON that `isoscope … --config` reads)."""

def symmetry(
    mesh: Mesh,
    distances: Optional[npt.ArrayLike] = None,
    k: int = 20,
    options: Optional[dict] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> Symmetry:
    """The intrinsic self-symmetry map (what `isoscope symmetry` computes; above
    options["multiresolution"]["above"] vertices, found on a decimation and lifted). distances: an (n, n)
    matrix to use instead of the mesh's own (read in place; do not change it during the call)."""

def correspond(
    mesh_x: Mesh,
    mesh_y: Mesh,
    distances_x: Optional[npt.ArrayLike] = None,
    distances_y: Optional[npt.ArrayLike] = None,
    k: int = 20,
    options: Optional[dict] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> Correspondence:
    """The correspondence X → Y with no prior map (what `isoscope correspond` computes). A mesh
    above options["multiresolution"]["above"] vertices (default 6000) is analysed on a decimation
    and the map lifted to every vertex; its distances are then not read."""

def evaluate(
    mesh_y: Mesh,
    map: Ids,
    truth_x: Ids,
    truth_y: Ids,
    flip_y: Optional[Ids] = None,
    distances_y: Optional[npt.ArrayLike] = None,
    threads: Optional[int] = None,
    progress: Optional[Progress] = None,
) -> Evaluation:
    """The geodesic error of `map` (X → Y) at the points truth_x of X, whose true images are
    truth_y on Y (0-based ids); flip_y: their mirrored images, to forgive a left/right flip."""

# The benchmark's units of work (what isoscope.cluster runs as tasks; see docs/CLUSTER.md).

class BenchmarkRun:
    """A benchmark run on the driver: `isoscope benchmark`'s plan (inputs checked, an earlier
    run's rows kept when its run-key.json holds, the work left) and the record each finished
    unit's row is appended to."""

    def __init__(
        self,
        pairs: Path,
        output: Path,
        data: Optional[Path] = None,
        cache: Optional[Path] = None,
        gt: str = "vts",
        half: str = "all",
        symmetry: bool = False,
        k: int = 20,
        options: Optional[str] = None,
    ) -> None: ...
    @property
    def job(self) -> str:
        """What every unit shares, as JSON (the unit functions' first argument)."""
    @property
    def pairs(self) -> list[tuple[str, str]]:
        """The pairs of the list (of the half asked for), in order."""
    @property
    def pairs_todo(self) -> list[tuple[str, str]]:
        """The pairs still to compute."""
    @property
    def symmetry_todo(self) -> list[str]:
        """The shapes whose symmetry map is still to compute."""
    @property
    def shapes(self) -> list[str]:
        """The shapes the work left reads (a benchmark_shape unit each)."""
    @property
    def output(self) -> str:
        """The output folder."""
    def record_pair(self, line: str) -> None:
        """Appends a pair's row (what benchmark_pair returned) to pairs.csv."""
    def record_symmetry(self, line: str) -> None:
        """Appends a symmetry map's row to symmetry.csv."""
    def record_pair_failure(self, a: str, b: str, error: str) -> None:
        """Records that the pair a → b failed (the run goes on)."""
    def record_symmetry_failure(self, a: str, error: str) -> None:
        """Records that the symmetry map of a failed."""
    def finish(
        self,
        report: Optional[Path] = None,
        jobs: int = 1,
        distances: float = 0.0,
        spectra: float = 0.0,
        maps: float = 0.0,
    ) -> str:
        """Writes summary.json, the plots and the report; returns the summary as JSON text."""

def benchmark_shape(job: str, name: str, threads: Optional[int] = None) -> dict:
    """A shape's D_g and spectrum into the job's cache; {"distances": s, "spectrum": s} spent
    computing each now (None: cached or not needed)."""

def benchmark_pair(job: str, a: str, b: str, threads: Optional[int] = None) -> str:
    """The correspondence a → b evaluated; its row as a CSV line of pairs.csv."""

def benchmark_symmetry(job: str, a: str, threads: Optional[int] = None) -> str:
    """The symmetry map of a evaluated; its row as a CSV line of symmetry.csv."""

def cache_mesh(path: Path, cache: Path, k: int = 20, threads: Optional[int] = None) -> dict:
    """A mesh's D_g (.npy) and top-k spectrum (.npz) into `cache` under keys of its content and
    the code's version: {"distances", "spectrum", "vertices", "seconds_distances",
    "seconds_spectrum"} (seconds None when cached)."""
