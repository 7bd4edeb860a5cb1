"""A recorded healthy background played at the sensor, in the shaft's order.

``background.recording`` names a healthy recording of the user's own machine.
The rig then plays it at the drive-end (right) accelerometer's y axis instead of
its synthetic lines, running noise, random force and stray impacts, while its
own bearing and fault forces still arrive through the transmission path: the
rig's faults on top of a real machine's background (issue 40). A recording has
been through a real mount already, so it joins the signal after the rig's
mount resonance and before its DAQ (``SensorChain.measure``); the rig's own
sensor noise (``sensor.noise_stddev``) still adds, so set it to 0 to hear the
recording's floor alone.

How it is played:

1. The recording is brought to the simulated rate once (polyphase, zero-phase
   anti-alias: ``scipy.signal.resample_poly``).
2. **In the shaft's order.** A rig sample at shaft angle θ reads the recording
   where its own shaft had turned by θ: position ``θ / ω_rec`` seconds, ``ω_rec``
   the recording's speed. So the recording's shaft lines stand at the rig's
   orders through any speed change, and a rig run at the recording's speed plays
   it at its own pace. Between samples it is read by linear interpolation.
3. **Looped without a click.** A recording of ``L`` samples is made periodic
   with period ``L - C`` by an equal-power cross-fade (sin / cos over ``C`` samples,
   ``CROSSFADE`` s) of its end into its start: the value and the power stay
   continuous where it wraps (for uncorrelated noise the variance is unchanged
   through the fade).

The result depends on the shaft angle alone, so it is the same whatever the
blocks, workers or order: datasets stay bit-identical.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

__all__ = ["RecordedBackground", "CROSSFADE", "loop_buffer"]

CROSSFADE = 0.05        # s


def loop_buffer(x: np.ndarray, fade: int) -> np.ndarray:
    """``x`` made periodic: its last ``fade`` samples faded into its first (equal power)."""
    x = np.asarray(x, dtype=float)
    fade = int(min(max(fade, 0), x.size // 4))
    if fade == 0:
        return x.copy()
    u = (np.arange(fade) + 0.5) / fade
    head = x[:fade] * np.sin(0.5 * math.pi * u) + x[-fade:] * np.cos(0.5 * math.pi * u)
    return np.concatenate([head, x[fade:-fade]])


class RecordedBackground:
    """The recording's acceleration (m/s^2) at the sensors, block by block.

    Args:
        signal: the recording, m/s^2.
        sample_rate: its rate (Hz).
        speed: its shaft speed (rad/s).
        rate: the simulated rate (Hz).
        sensors: accelerometers (x, y each); the recording plays on the last one's y.
    """

    def __init__(self, signal, sample_rate: float, speed: float, rate: float,
                 sensors: int = 2):
        from scipy import signal as sig

        x = np.asarray(signal, dtype=float)
        x = x - x.mean()
        ratio = Fraction(float(rate) / float(sample_rate)).limit_denominator(1000)
        if ratio != 1:
            x = sig.resample_poly(x, ratio.numerator, ratio.denominator)
        self.rate = float(rate)
        self.sensors = int(sensors)
        self.buffer = loop_buffer(x, int(round(CROSSFADE * self.rate)))
        self.samples_per_rad = self.rate / float(speed)

    def at(self, angle: np.ndarray) -> np.ndarray:
        """The recording at shaft angles ``angle`` (rad, from the start of the run)."""
        n = self.buffer.size
        pos = np.mod(np.asarray(angle, dtype=float) * self.samples_per_rad, n)
        i = np.floor(pos).astype(np.int64)
        frac = pos - i
        return self.buffer[i % n] * (1.0 - frac) + self.buffer[(i + 1) % n] * frac

    def lines(self, start: int, out: np.ndarray) -> np.ndarray:
        """(n, 2 sensors) in m/s^2: the recording on the last sensor's y, zero elsewhere.
        ``out``: the kernel's rows (column 22 the shaft angle, rad)."""
        result = np.zeros((out.shape[0], 2 * self.sensors))
        result[:, -1] = self.at(out[:, 22])
        return result
