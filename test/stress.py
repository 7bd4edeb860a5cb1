"""Run the test suite under CPU load: ``make test-stress`` (not part of ``make test``).

    .venv/bin/python test/stress.py [--hogs 2] [--nice 2] [-- PYTEST ARGS]

Starts ``--hogs`` busy-loop processes (a Python ``stress --cpu``: each spins on
arithmetic, at the default priority), then runs pytest at ``nice`` ``--nice``, so
on a 2-core machine the suite gets less than half of each core. The tests scale
their waits from a calibration they run at start (``test/timing.py``), so they see
the load and say so in pytest's header. The hogs stop when the suite ends, however
it ends; the exit code is pytest's.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time


def hog(stop_at: float) -> None:
    """Spin on arithmetic until ``stop_at`` (a monotonic time), or until killed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent stops us, not Ctrl-C
    x = 1.0
    while time.monotonic() < stop_at:
        for _ in range(100_000):
            x = x * 1.0000001 + 1e-9


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hogs", type=int, default=2, help="busy processes (default 2)")
    parser.add_argument("--nice", type=int, default=2,
                        help="niceness of the suite against the hogs' 0 (default 2)")
    parser.add_argument("--limit", type=float, default=3600.0,
                        help="the hogs stop by themselves after this many seconds")
    parser.add_argument("pytest_args", nargs=argparse.REMAINDER,
                        help="arguments for pytest (after --)")
    opts = parser.parse_args(argv)
    args = [a for a in opts.pytest_args if a != "--"]
    stop_at = time.monotonic() + opts.limit
    hogs = [mp.Process(target=hog, args=(stop_at,), daemon=True) for _ in range(opts.hogs)]
    for p in hogs:
        p.start()
    print(f"stress: {opts.hogs} CPU hogs (pids {', '.join(str(p.pid) for p in hogs)}), "
          f"suite at nice {opts.nice}", flush=True)
    try:
        cmd = ["nice", "-n", str(opts.nice), sys.executable, "-m", "pytest", *args]
        return subprocess.call(cmd, env=dict(os.environ))
    finally:
        for p in hogs:
            p.terminate()
        for p in hogs:
            p.join(5)


if __name__ == "__main__":
    sys.exit(main())
