"""Bounds for tests that wait on wall-clock time, scaled to the machine that runs them.

A test that waits for a condition waits on the condition itself, and gives up only
after ``bound(seconds)``: the bound that was generous on the machine the test was
written on, times how much slower this machine is right now. The slowness comes
from a calibration run once per test session:

- a fixed piece of CPU work (a Python loop and numpy FFTs, the suite's own mix) is
  timed five times, and its median is compared with ``REFERENCE_S``, the median on
  the 2-core development VM with nothing else running;
- the median, not the best, so that a machine shared with other work counts as slow:
  with two CPU hogs on two cores the work gets about half a core and the slowness
  comes out near 2;
- never below 1, so a fast machine keeps the written bounds;
- measured again every ``REFRESH_S`` while the suite runs, and the larger value
  holds, since a machine's load changes (a CPU hog that starts after the suite).

``BEARING_SIM_TEST_SLOWNESS`` sets the factor instead (``make test-stress`` uses the
measurement; set it by hand to rehearse a slower machine). Nothing here measures
speed: speed lives in ``benchmarks/``. A bound only decides how long a test waits
before it says a condition never came.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

__all__ = ["SLOWNESS", "bound", "calibrate", "slowness"]

#: Median seconds of ``_work`` on the development VM (2-core AMD EPYC, idle).
REFERENCE_S = 0.021


def _work() -> int:
    s = 0
    for i in range(150_000):
        s += i * i % 7
    x = np.random.default_rng(0).standard_normal(1 << 16)
    for _ in range(10):
        np.fft.rfft(x)
    return s


def calibrate(runs: int = 5) -> float:
    """This machine's slowness against the development VM now (>= 1)."""
    _work()                                  # warm caches and numpy's FFT plan
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        _work()
        times.append(time.perf_counter() - started)
    return max(1.0, statistics.median(times) / REFERENCE_S)


def _override() -> float | None:
    text = os.environ.get("BEARING_SIM_TEST_SLOWNESS", "").strip()
    if not text:
        return None
    value = float(text)
    if not value >= 1.0:
        raise ValueError(f"BEARING_SIM_TEST_SLOWNESS = {text!r}: must be a number >= 1")
    return value


#: How much longer than on the development VM a wait may take here (>= 1), at start.
SLOWNESS = _override() or calibrate()

#: A machine's load changes while the suite runs (another job starts, a hog begins), so
#: the slowness is measured again when it is REFRESH_S old, and the larger one holds.
REFRESH_S = 30.0
_latest = [SLOWNESS, time.monotonic()]


def slowness() -> float:
    """This machine's slowness now: the start's, or a later measurement if larger."""
    if _override() is None and time.monotonic() - _latest[1] > REFRESH_S:
        _latest[0] = calibrate(3)
        _latest[1] = time.monotonic()
    return max(SLOWNESS, _latest[0])


def bound(seconds: float) -> float:
    """``seconds`` (a generous bound on the development VM) scaled to this machine (s)."""
    return float(seconds) * slowness()
