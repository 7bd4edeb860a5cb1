"""The drive: shaft speed as a ramp-limited function of the sample index.

Speed is a pure function of the sample index and the last set-point's origin,
so the profile of a run never depends on how it is cut into blocks::

    >>> ramp = SpeedRamp(initial=100.0, max_acceleration=1000.0, sample_rate=1000)
    >>> ramp.set_target(101.0, at_sample=0)
    >>> w, acc = ramp.profile(0, 4)
    >>> w.tolist(), acc.tolist()
    ([100.0, 101.0, 101.0, 101.0], [1000.0, 0.0, 0.0, 0.0])
"""

from __future__ import annotations

import numpy as np

__all__ = ["SpeedRamp"]


class SpeedRamp:
    """Shaft speed (rad/s) ramped towards a target at a bounded acceleration (rad/s^2)."""

    def __init__(self, initial: float, max_acceleration: float, sample_rate: int):
        self.sample_rate = int(sample_rate)
        self.max_acceleration = float(max_acceleration)
        self._origin = 0          # sample index where the current ramp starts
        self._w0 = float(initial)  # speed at the origin
        self.target = float(initial)

    def speed_at(self, sample: int) -> float:
        """Shaft speed (rad/s) at the start of sample ``sample``."""
        return float(self._speeds(np.array([sample]))[0])

    def _speeds(self, idx: np.ndarray) -> np.ndarray:
        if self.target == self._w0:
            return np.full(idx.shape, self._w0)
        sign = 1.0 if self.target > self._w0 else -1.0
        elapsed = np.maximum(idx - self._origin, 0) / self.sample_rate
        w = self._w0 + sign * self.max_acceleration * elapsed
        return np.minimum(w, self.target) if sign > 0 else np.maximum(w, self.target)

    def set_target(self, target: float, at_sample: int) -> None:
        """Ramp from the speed at ``at_sample`` towards ``target`` (rad/s)."""
        self._w0 = self.speed_at(at_sample)
        self._origin = int(at_sample)
        self.target = float(target)

    def set_max_acceleration(self, value: float, at_sample: int) -> None:
        """Change the ramp rate (rad/s^2) from ``at_sample`` on, keeping speed continuous."""
        self._w0 = self.speed_at(at_sample)
        self._origin = int(at_sample)
        self.max_acceleration = float(value)

    def profile(self, start: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Speeds at samples ``start .. start+n-1`` and the acceleration over each sample."""
        if self.target == self._w0:        # a steady speed: what the general path gives
            return np.full(n, self._w0), np.zeros(n)
        w = self._speeds(np.arange(start, start + n + 1))
        return w[:-1].copy(), np.diff(w) * self.sample_rate

    def time_to_target(self, sample: int) -> float:
        """Seconds from ``sample`` until the target is reached."""
        return abs(self.target - self.speed_at(sample)) / self.max_acceleration

    def __repr__(self) -> str:
        return (f"SpeedRamp(target={self.target!r} rad/s, "
                f"max_acceleration={self.max_acceleration!r} rad/s^2)")

