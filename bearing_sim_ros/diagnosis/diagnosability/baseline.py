"""A plain raw-envelope detector: the baseline a real detector must beat.

It does what a first attempt does: the squared envelope spectrum of the raw
window (Method 1 of Smith & Randall), with no band selection, no removal of
the machine's discrete lines and no order tracking, and it reads the same
line families as the reference detector (``diagnosis.py``) at the window's
mean speed. The family whose mean line SNR is largest wins if it reaches
``line_threshold``; otherwise the bearing is called healthy.

On the clean presets it finds almost everything; on the realistic ones the
machine's background and the housing's path bury what it looks for
(``bearing-sim benchmark-detector --grid realistic --detector
bearing_sim_ros.diagnosis.diagnosability.baseline:RawEnvelopeDetector``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ...dsp import analysis
from ..detector import _families
from ...physics.kinematics import Frequencies
from .methods import squared_envelope_spectrum

__all__ = ["RawEnvelopeDetector", "RawVerdict"]


@dataclass(frozen=True)
class RawVerdict:
    kind: str                       # none, outer, inner or ball
    scores: dict = field(default_factory=dict)   # family -> mean line SNR (dB)


class RawEnvelopeDetector:
    """Sliding-window raw-envelope detector (the benchmark's detector interface).

    Args:
        ratios: characteristic frequencies over f_R.
        sample_rate: Hz.
        window: analysed span (s).
        line_threshold: a family's mean line SNR (dB) that makes a fault.
    """

    def __init__(self, ratios: Frequencies, sample_rate: float, *, window: float = 1.0,
                 line_threshold: float = 12.0):
        self.ratios = ratios
        self.fs = float(sample_rate)
        self.window = float(window)
        self.line_threshold = float(line_threshold)
        self._blocks: deque = deque()
        self._samples = 0

    def push(self, t0: float, samples: np.ndarray, angle: float, speed: float) -> None:
        samples = np.asarray(samples, dtype=float)
        self._blocks.append((samples, float(speed)))
        self._samples += samples.size
        need = int(round(self.window * self.fs))
        while self._blocks and self._samples - self._blocks[0][0].size >= need:
            self._samples -= self._blocks.popleft()[0].size

    def evaluate(self) -> RawVerdict | None:
        need = int(round(self.window * self.fs))
        if self._samples < need:
            return None
        x = np.concatenate([b[0] for b in self._blocks])[-need:]
        speed = float(np.mean([b[1] for b in self._blocks]))
        f_r = speed / (2 * math.pi)
        if f_r <= 0:
            return RawVerdict("none")
        spec = squared_envelope_spectrum(x, self.fs)
        scores = {kind: float(np.mean([analysis.line_snr(spec, order * f_r, tol=1.0)
                                       for _, order in lines]))
                  for kind, lines in _families(self.ratios).items()}
        best = max(scores, key=scores.get)
        return RawVerdict(best if scores[best] >= self.line_threshold else "none", scores)
