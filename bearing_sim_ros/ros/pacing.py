"""The rig node's pacing: each block when it is due, on a thread of its own.

A steady clock anchors simulated time to wall time; a rig that falls more than
``MAX_LAG`` behind is re-anchored (the stream stays contiguous, simulated time
falls behind wall time), and at ``real_time_factor`` 0 it runs free in bursts.
Mixed into :class:`~bearing_sim_ros.ros.core.RigNodeCore`; no rclpy here, so the
pacing is what it is whatever the executor.
"""

from __future__ import annotations

import functools
import threading
import time

from ..io.sink_thread import name_os_thread

__all__ = ["Pacing", "MAX_CATCH_UP", "MAX_LAG", "BURST", "YIELD", "IDLE", "STARTUP_WAIT"]

MAX_CATCH_UP = 5      # blocks per tick when behind
MAX_LAG = 1.0         # wall seconds behind before pacing is re-anchored
BURST = 0.02          # wall seconds of work per tick when real_time_factor is 0
YIELD = 2e-4          # s the pacing thread sleeps between bursts, so callbacks get the lock
IDLE = 0.5            # s between looks while streaming is stopped (a change wakes it sooner)
STARTUP_WAIT = 10.0   # s the first block waits at most for a dashboard asked for at launch


def _between_blocks(method):
    """Run ``method`` under the node's lock, so between two blocks of the pacing thread."""
    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return locked


class Pacing:
    """The pacing thread and its clock (a mixin of RigNodeCore)."""

    def _anchor(self) -> None:
        """Tie the current simulation sample to the current wall time."""
        first = self._anchor_wall is None
        self._anchor_wall = self._wall()
        self._anchor_sample = self.session.sample
        if first:    # the achieved rate is measured from the first block on
            self._window = (self._anchor_wall, self.session.time)

    def _begin(self) -> None:
        """First spin of the executor: start the pacing thread."""
        with self._lock:
            if self._begin_timer is not None:
                self.destroy_timer(self._begin_timer)
                self._begin_timer = None
            if self._pacer is None and not self._halt.is_set():
                self._start_pacing()

    def _start_pacing(self) -> None:
        """Start streaming: the pacing thread, from the current state."""
        self._halt.clear()
        self._pacer = threading.Thread(target=self._pace, name="pacing", daemon=True)
        self._pacer.start()

    def _pace(self) -> None:
        """The pacing thread: each block when it is due, and no wake-up in between."""
        name_os_thread("pacing")
        # A dashboard asked for at launch is up before the first block: the viewer sees
        # the run from t = 0, and importing rerun and starting its server (about a
        # second of the GIL) do not compete with the first blocks' deadlines. Bounded,
        # so a viewer that hangs delays the stream by STARTUP_WAIT at most.
        end = time.monotonic() + STARTUP_WAIT
        while not self._halt.is_set() and not self.dashboard.wait_opening(0.1):
            if time.monotonic() > end:
                self._say("warning", f"rerun {self.dashboard.mode} still opening after "
                                     f"{STARTUP_WAIT:g} s; streaming starts without it")
                break
        while not self._halt.is_set():
            try:
                with self._lock:
                    delay = self.tick()
            except Exception as exc:  # noqa: BLE001 - reported, and a change retries
                with self._lock:
                    self.integrator_error = f"the pacing thread failed: {exc!r}"
                self._say("error", f"{self.integrator_error}; streaming stopped; a parameter "
                                   "change or speed command retries")
                delay = None
            if delay is None:
                delay = IDLE
            if delay > 0.0:
                self._wake.wait(delay)
                self._wake.clear()
            else:
                time.sleep(YIELD)

    def _stop_pacing(self) -> None:
        self._halt.set()
        self._wake.set()
        pacer, self._pacer = self._pacer, None
        if pacer is not None and pacer is not threading.current_thread():
            pacer.join()

    def _due_wall(self, sample: int) -> float:
        """Wall time at which ``sample`` is due under the current anchor (s)."""
        if self._anchor_wall is None:
            self._anchor()
        fs = self.config.sampling.rate
        return self._anchor_wall + (sample - self._anchor_sample) / (fs * self.real_time_factor)

    def tick(self) -> float | None:
        """Produce the blocks that are due (the pacing thread calls it under the lock).

        Returns:
            Wall seconds until the next block is due (0: go on at once), or None
            while streaming is stopped.
        """
        if self.integrator_error:
            return None
        if self._anchor_wall is None:
            self._anchor()
        n = self.config.sampling.block_size
        if self.real_time_factor == 0:
            deadline = self._wall() + BURST
            while self._wall() < deadline:
                if self.step() is None:
                    return None
            return 0.0
        produced = 0
        while self._due_wall(self.session.sample + n) <= self._wall():
            if produced == MAX_CATCH_UP:
                return 0.0
            if self.step() is None:
                return None
            produced += 1
        lag = self._wall() - self._due_wall(self.session.sample + n)
        if lag > MAX_LAG:
            self.re_anchors += 1
            self.get_logger().warning(
                f"{lag:.2f} s behind real time at real_time_factor {self.real_time_factor:g}; "
                "re-anchoring pacing (the stream stays contiguous, simulation time falls "
                "behind wall time)")
            self._anchor()
        return max(0.0, self._due_wall(self.session.sample + n) - self._wall())
