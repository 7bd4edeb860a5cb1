"""The rig node's ``/diagnostics``: pacing, losses, rejections, integrator and sinks, 1 Hz.

Mixed into :class:`~bearing_sim_ros.ros.core.RigNodeCore`.
"""

from __future__ import annotations

import math

import numpy as np

from ..io import messages
from .convert import to_msg
from .lifecycle import context_down
from .pacing import _between_blocks

__all__ = ["Diagnostics"]


class Diagnostics:
    """The 1 Hz status and the latency it reports (a mixin of RigNodeCore)."""

    def latency_percentiles(self) -> tuple[float, float]:
        """(p50, p99) of block latency over the recent window (s), NaN before any block."""
        if not self._latency:
            return math.nan, math.nan
        arr = np.asarray(self._latency)
        return float(np.percentile(arr, 50)), float(np.percentile(arr, 99))

    @_between_blocks
    def publish_diagnostics(self) -> None:
        """The 1 Hz ``/diagnostics`` status: pacing, losses, rejections, integrator."""
        now, sim = self._wall(), self.session.time
        w0, s0 = self._window
        achieved = math.nan
        if self._anchor_wall is not None and now - w0 >= 0.5:   # too short a window is noise
            achieved = (sim - s0) / (now - w0)
            self._window = (now, sim)
        p50, p99 = self.latency_periods()
        target = self.real_time_factor
        lag = (now - self._due_wall(self.session.sample)
               if target > 0 and self._anchor_wall is not None
               and self.streaming_state == "on" else 0.0)
        behind = (target > 0 and math.isfinite(achieved) and achieved < 0.95 * target
                  and self.streaming_state == "on")
        if self.streaming_state == "inactive":
            level, text = messages.OK, "inactive (lifecycle): configured, not streaming"
        elif self.integrator_error:
            level, text = messages.ERROR, (f"streaming stopped: {self.integrator_error}; a "
                                           "parameter change or speed command retries")
        elif self.recording_error:
            level, text = messages.WARN, f"recording failed: {self.recording_error}"
        elif behind or lag > 2.0 / self.config.sampling.block_rate:
            level, text = messages.WARN, (f"behind real time: achieved {achieved:.3f} of "
                                          f"{target:g}, lag {lag:.3f} s")
        else:
            level, text = messages.OK, "streaming"
        if level == messages.WARN and now - self._behind_logged > 10.0:
            self._behind_logged = now
            self.get_logger().warning(text)
        hw = self.get_fully_qualified_name()
        values = {
            "real_time_factor_target": target, "real_time_factor_achieved": achieved,
            "sim_time_s": sim, "lag_s": lag, "blocks_published": self.blocks_published,
            "dropped_blocks": self.dropped, "overruns": self.overruns,
            "re_anchors": self.re_anchors, "latency_p50_blocks": p50,
            "latency_p99_blocks": p99, "rejected_speed_commands": self.rejected_commands,
            "integrator_steps": self.session.steps,
            "streaming": ("stopped" if self.integrator_error else self.streaming_state),
            "integrator_error": self.integrator_error or "none",
            "sinks": ",".join(type(s).__name__ for s in self.sinks) or "none",
            "recording": (str(self.recording.recorder.path) if self.recording else
                          (f"failed: {self.recording_error}" if self.recording_error else "off")),
            "record_root": str(self.record_root),
            "record_min_free_bytes": self.config.rig.record_min_free_bytes,
            "record_free_bytes": self.recording.free if self.recording else -1,
            "rerun": self.dashboard.status(self.config.rig.rerun),
            # Blocks for which the pacing thread had to wait for a sink's writer thread.
            "record_writer_waits": self.recording.waits if self.recording else 0,
            "rerun_writer_waits": getattr(self.viewer, "waits", 0),
        }
        out = messages.diagnostics(hw, sim, [(level, f"{hw}: rig", text, values)])
        try:
            self._pubs["/diagnostics"].publish(to_msg(out))
        except Exception:  # noqa: BLE001
            if not context_down(self):
                raise

    def latency_periods(self) -> tuple[float, float]:
        """(p50, p99) block latency in block periods."""
        p50, p99 = self.latency_percentiles()
        period = 1.0 / self.config.sampling.block_rate
        return p50 / period, p99 / period
