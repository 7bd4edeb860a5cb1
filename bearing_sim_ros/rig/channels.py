"""What a session gives: its channels, a block of them, and the ground truth beside it.

Plain data: the channel table (kernel output columns and units), :class:`Block`,
:class:`FaultState`, :class:`GroundTruth`, and the session's two errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..physics.defects import Defect
from ..physics.kinematics import Frequencies

__all__ = ["Block", "GroundTruth", "FaultState", "SpeedCommandError", "IntegratorError",
           "CHANNELS", "OUTPUT_CHANNELS", "CHANNEL_COLUMNS", "BEARING_NAMES"]

#: Channel name -> (kernel output columns, unit). ``<b>/accel`` is added by the sensor model.
CHANNELS = {
    "right/displacement": ((0, 1), "m"),
    "disk/displacement": ((2, 3), "m"),
    "left/displacement": ((4, 5), "m"),
    "right/velocity": ((6, 7), "m/s"),
    "disk/velocity": ((8, 9), "m/s"),
    "left/velocity": ((10, 11), "m/s"),
    "right/accel_true": ((12, 13), "m/s^2"),
    "left/accel_true": ((16, 17), "m/s^2"),
    "left/force": ((18, 19), "N"),
    "right/force": ((20, 21), "N"),
    "shaft/angle": ((22,), "rad"),
    "shaft/speed": ((23,), "rad/s"),
    "cage/angle": ((24,), "rad"),
}
assert all(cols == tuple(range(cols[0], cols[-1] + 1)) for cols, _ in CHANNELS.values()), \
    "a channel's columns must be adjacent: a Block holds them as one slice of the rows"
BEARING_NAMES = ("left", "right")
#: Every channel of a Block, in a fixed order.
OUTPUT_CHANNELS = tuple(CHANNELS) + ("left/accel", "right/accel")
#: Columns of each channel (0 for a 1-D one), ``t`` first: the shape of an NPZ run.
CHANNEL_COLUMNS = {"t": 0, **{name: (0 if len(CHANNELS[name][0]) == 1 else
                                     len(CHANNELS[name][0])) if name in CHANNELS else 2
                              for name in OUTPUT_CHANNELS}}


class SpeedCommandError(ValueError):
    """A speed set-point is not finite or outside [0, speed.max]."""


class IntegratorError(RuntimeError):
    """The state became non-finite or left the physical range."""


@dataclass(frozen=True)
class Block:
    """One block of samples.

    Attributes:
        seq: block counter from 0.
        start: sample index of the first sample.
        sample_rate: samples per second (Hz).
        channels: name -> array (n,) or (n, 2), SI units (see ``CHANNELS``).
    """

    seq: int
    start: int
    sample_rate: int
    channels: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.channels["shaft/speed"].shape[0])

    @property
    def t0(self) -> float:
        """Simulation time of the first sample (s)."""
        return self.start / self.sample_rate

    @property
    def t(self) -> np.ndarray:
        """Simulation time of every sample (s)."""
        return np.arange(self.start, self.start + self.n) / self.sample_rate

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]


@dataclass(frozen=True)
class FaultState:
    """A defect in the rig and when it appeared (ground truth)."""

    defect: Defect
    onset: float  # s
    #: share of the time the defect is under load at the rig's rest position (0 = never,
    #: so it makes no impacts); see ``defects.load_zone_fraction``
    load_fraction: float = 1.0

    @property
    def loaded(self) -> bool:
        return self.load_fraction > 0.0


@dataclass(frozen=True)
class GroundTruth:
    """What a diagnosis should find, at simulation time ``time``."""

    time: float                 # s
    speed: float                # rad/s
    target_speed: float         # rad/s
    frequencies: Frequencies    # Hz at ``speed``
    faults: tuple[FaultState, ...] = field(default_factory=tuple)
    growing: frozenset = frozenset()   # identities of defects whose size is changing

    @property
    def healthy(self) -> bool:
        return not self.faults

    @property
    def health(self) -> str:
        """``healthy``, ``faulty`` or ``fault growing``."""
        if not self.faults:
            return "healthy"
        return "fault growing" if self.growing else "faulty"
