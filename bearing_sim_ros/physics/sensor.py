"""Measurement models: what an accelerometer reports of the journal acceleration.

The model is an output function of the simulated state (python-control's
``outfcn``), kept apart from the dynamics. Every random part draws from its
own stream, so turning one on never changes the numbers of another, and the
draws are consumed sample by sample: a run gives the same numbers however it
is cut into blocks.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from .params import SensorParams

__all__ = ["Accelerometer", "streams"]

STREAMS = ("noise", "bias", "drift", "slip")


def streams(seed: int) -> dict[str, np.random.Generator]:
    """Independent generators for each random part of the rig, from one seed."""
    children = np.random.SeedSequence(seed).spawn(len(STREAMS))
    return {name: np.random.default_rng(child) for name, child in zip(STREAMS, children)}


class Accelerometer:
    """measured = sensitivity * a + bias + drift + noise, on each channel (m/s^2).

    Args:
        params: sensor parameters.
        channels: number of channels measured together.
        sample_rate: samples per second (Hz), for the drift's time constant.
        rngs: generators named ``noise``, ``bias`` and ``drift`` (see ``streams``).
    """

    def __init__(self, params: SensorParams, channels: int, sample_rate: float, rngs):
        self.params = params
        self.channels = channels
        self.sample_rate = float(sample_rate)
        self._rng = rngs
        self.bias = params.bias_mean + params.bias_stddev * rngs["bias"].standard_normal(channels)
        self._drift_state = np.zeros((1, channels))
        self._set_drift_filter()

    def _set_drift_filter(self) -> None:
        p = self.params
        phi = math.exp(-1.0 / (self.sample_rate * p.dynamic_bias_correlation_time))
        # Stationary AR(1): x[k+1] = phi x[k] + sigma sqrt(1 - phi^2) w[k].
        self._drift_gain = p.dynamic_bias_stddev * math.sqrt(max(1.0 - phi * phi, 0.0))
        self._drift_a = np.array([1.0, -phi])

    def update(self, params: SensorParams) -> None:
        """Change noise, sensitivity or drift parameters in place (bias stays drawn)."""
        if (params.bias_mean, params.bias_stddev) != (self.params.bias_mean,
                                                      self.params.bias_stddev):
            self.bias = (params.bias_mean + params.bias_stddev
                         * self._rng["bias"].standard_normal(self.channels))
        self.params = params
        self._set_drift_filter()

    def measure(self, true_accel: np.ndarray) -> np.ndarray:
        """Measured acceleration (m/s^2), shape (n, channels), from the true one."""
        p = self.params
        out = p.sensitivity * np.asarray(true_accel, dtype=np.float64) + self.bias
        if p.dynamic_bias_stddev > 0.0:
            w = self._rng["drift"].standard_normal(out.shape) * self._drift_gain
            drift, self._drift_state = signal.lfilter([1.0], self._drift_a, w, axis=0,
                                                      zi=self._drift_state)
            out += drift
        if p.noise_stddev > 0.0:
            out += p.noise_stddev * self._rng["noise"].standard_normal(out.shape)
        return out
