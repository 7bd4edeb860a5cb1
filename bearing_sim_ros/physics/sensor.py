"""Measurement models: what an accelerometer reports of the journal acceleration.

The model is an output function of the simulated state (python-control's
``outfcn``), kept apart from the dynamics.
"""

from __future__ import annotations

import numpy as np

from .params import SensorParams

__all__ = ["Accelerometer"]


class Accelerometer:
    """White-noise accelerometer on each channel.

    Args:
        params: sensor parameters (noise in m/s^2).
        channels: number of channels measured together.
        rng: the random stream; draws are consumed sample by sample, so
            a run gives the same numbers however it is cut into blocks.
    """

    def __init__(self, params: SensorParams, channels: int, rng: np.random.Generator):
        self.params = params
        self.channels = channels
        self.rng = rng

    def measure(self, true_accel: np.ndarray) -> np.ndarray:
        """Measured acceleration (m/s^2), shape (n, channels), from the true one."""
        out = np.array(true_accel, dtype=np.float64, copy=True)
        if self.params.noise_stddev > 0.0:
            out += self.params.noise_stddev * self.rng.standard_normal(out.shape)
        return out
