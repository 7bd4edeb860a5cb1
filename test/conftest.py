"""Shared fixtures: the paper's configuration and cached simulated runs."""

from __future__ import annotations

import os
import random
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.io import rerun_server  # noqa: F401 - before rerun, as in the node (RUST_LOG)
from bearing_sim_ros.rig.session import Session, concatenate

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "paper_jis6306.yaml"
FS = 48000
SETTLE = 0.3  # s, model.md: start from static equilibrium and discard 0.3 s

# Every node a test starts stays on this machine, in a domain of its own.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.Random(os.getpid()).randint(1, 100)))


def paper_config(**overrides):
    """The paper's configuration with dotted-key overrides (``fault__type`` -> ``fault.type``)."""
    return load_config(PAPER, {k.replace("__", "."): v for k, v in overrides.items()})


def simulate(config, duration: float, settle: float = SETTLE):
    """Run ``duration`` s and return the channels after ``settle`` s (dict of arrays)."""
    session = Session(config)
    data = concatenate(session.run(duration))
    keep = data["t"] >= settle - 0.5 / config.sampling.rate
    return session, {k: v[keep] for k, v in data.items()}


@pytest.fixture(scope="session")
def paper_run():
    """The paper case, 2.3 s: 2 s analysed after the 0.3 s transient."""
    return simulate(paper_config(), 2.3)


@pytest.fixture(scope="session")
def healthy_run():
    """The paper's rig with no defect, same span."""
    return simulate(paper_config(fault__type="none"), 2.3)


def rel_rms(a, b):
    """RMS of a - b over the AC RMS of b (mean removed, so offsets cannot flatter)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.std(b))


def pytest_report_header(config):
    """Say which kernel path runs and how slow this machine is, at the top of every run."""
    from bearing_sim_ros.physics import compiled
    from timing import SLOWNESS

    path = ("numba's JIT (BEARING_SIM_NO_AOT is set)" if os.environ.get(compiled.NO_AOT)
            else "the ahead-of-time twins where built (make aot), else numba's JIT")
    return [f"bearing_sim_ros: kernel from {path}",
            f"bearing_sim_ros: this machine's slowness {SLOWNESS:.2f} (test/timing.py; waits "
            "scale by it)"]


#: Helpers that multiprocessing (Dask's LocalCluster) starts for the life of the
#: interpreter, and that end when it does: not left behind by a test.
INTERPRETER_HELPERS = ("multiprocessing.resource_tracker", "multiprocessing.forkserver")


def _children():
    """(pid, command line) of this process's live children, from /proc, but the helpers
    multiprocessing keeps for the interpreter's life."""
    me, found = os.getpid(), []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if int(stat[1]) == me and stat[0] != "Z" and not any(h in cmd for h in
                                                              INTERPRETER_HELPERS):
            found.append((int(entry.name), cmd.strip()))
    return found


@pytest.fixture(scope="session", autouse=True)
def no_process_left_behind():
    """Fail the run loudly if a test left a process running (a node, a server, a worker):
    it would share the machine and the DDS domain with every later test. Torn down
    last, after every other fixture has ended what it started."""
    yield
    import signal
    import time

    left = _children()
    deadline = time.monotonic() + 5.0
    while left and time.monotonic() < deadline:      # one that is ending right now
        time.sleep(0.1)
        left = _children()
    for pid, _ in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    assert not left, f"processes left running at the end of the suite: {left}"
