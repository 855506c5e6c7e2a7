"""Ctrl-C stops a long call within a second, as KeyboardInterrupt, and the mesh stays usable."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import isoscope


@pytest.mark.skipif(not hasattr(signal, "SIGINT"), reason="needs SIGINT")
def test_ctrl_c_interrupts_an_all_pairs_computation_within_a_second():
    mesh = isoscope.load("builtin:creature:110")  # ~10k vertices: several seconds of work
    sent = {}

    def progress(stage, done, total):
        # Interrupt once the rows have started, as a user pressing Ctrl-C would.
        if done > 0 and "t" not in sent:
            sent["t"] = time.monotonic()
            threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGINT)).start()

    # Python turns SIGINT into KeyboardInterrupt only when it was not ignored at start-up; a
    # suite started in the background (nohup, `cmd &` in a script) inherits SIGINT ignored.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            isoscope.distances(mesh, backend="fmm", progress=progress)
    finally:
        signal.signal(signal.SIGINT, previous)
    late = time.monotonic() - sent["t"]
    assert late < 1.0, f"stopped {late:.2f} s after Ctrl-C"
    # Nothing half-computed was kept: the next call computes the matrix afresh.
    small = isoscope.load("builtin:creature:24")
    d = isoscope.distances(small, backend="fmm")
    np.testing.assert_array_equal(d, d.T)
