"""Shared fixtures: the repository's paths, the CLI binary, the real data (skip/require rule)."""

import os
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def data_dir(sub):
    """`../shared/data/<sub>` (or under $ISOSCOPE_DATA); skips when absent, fails when
    ISOSCOPE_REQUIRE_DATA=1, as the Rust tests do."""
    root = Path(os.environ.get("ISOSCOPE_DATA", REPO.parent / "shared" / "data"))
    d = root / sub
    if d.is_dir():
        return d
    if os.environ.get("ISOSCOPE_REQUIRE_DATA") == "1":
        pytest.fail(f"ISOSCOPE_REQUIRE_DATA=1 but {d} is missing")
    pytest.skip(f"{d} is missing (set ISOSCOPE_DATA)")


@pytest.fixture(scope="session")
def cli():
    """The `isoscope` binary: $ISOSCOPE_CLI, else the workspace's release or debug build, else
    PATH. Missing: a failure in CI, a skip elsewhere."""
    candidates = [os.environ.get("ISOSCOPE_CLI")]
    candidates += [str(REPO / "target" / p / "isoscope") for p in ("release", "debug")]
    candidates.append(shutil.which("isoscope"))
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return c
    if os.environ.get("CI"):
        pytest.fail("no isoscope binary (build it with cargo, or set ISOSCOPE_CLI)")
    pytest.skip("no isoscope binary (set ISOSCOPE_CLI)")
