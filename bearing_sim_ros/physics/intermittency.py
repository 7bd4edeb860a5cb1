"""Intermittent ball contact: a spall on a ball leaves the rolling track and comes back.

A ball in a deep-groove bearing is not held to one spin axis: the axis
wanders as the ball is pushed around by the cage, the races and the
lubricant, so a spall on the ball touches the races only while it lies on
the band that rolls against them, and its impacts come and go. That is why
ball faults are the hardest of the CWRU records (Smith & Randall, "Rolling
element bearing diagnostics using the Case Western Reserve University data:
a benchmark study", MSSP 64-65, 2015, section 5.2: no ball record shows the
classic symptoms clearly, and several show no ball signature at all).

The model. The spall's latitude ``lambda`` on the ball, measured from the
centre line of the rolling track, is a stationary Gauss-Markov
(Ornstein-Uhlenbeck) process with mean ``fault.ball_track_offset``, standard
deviation ``fault.ball_axis_wander`` and correlation time
``fault.ball_axis_correlation_time``, sampled at the simulated rate::

    lambda[k+1] = mu + phi (lambda[k] - mu) + sigma sqrt(1 - phi^2) w[k],
    phi = exp(-1 / (fs tau)),   lambda[0] ~ N(mu, sigma^2)

The spall strikes while it overlaps the track: ``|lambda| <= lambda_w`` with
``sin(lambda_w) = (track_width / 2 + l / 2) / (d / 2)`` (the band's half-width
``b = fault.ball_track_width / 2`` plus the spall's radius, over the ball's
radius). How hard it strikes depends on how much of it the contact crosses:
the ball sinks by the sag of the longest chord of the (round) spall within
the band, ``l' = 2 sqrt((l/2)^2 - y^2)`` at the lateral distance
``y = max(0, (d/2) sin|lambda| - b)`` of the spall's centre from the band's
edge, so the drop is ``u(l')`` (``defects.compression_drop``), the full one
while the spall's centre lies within the band and less as it slides out.
The drop is kept in ``LEVELS`` steps, rounded up (so any overlap strikes), so
that it changes only a few times a second. While the spall is off the track
its window drops no compression; the kinematics (the exact 2 BSF comb and
its phase, the window's width) are untouched, and only the passages' depths
change. The share of time on the track, and so of passages with an impact,
is::

    P = Phi((lambda_w - mu) / sigma) - Phi((-lambda_w - mu) / sigma)

With ``ball_axis_wander = 0`` (the default) the spall never leaves the track.
Changes of state fall on simulated samples, where the kernel's steps end
anyway, so the integrator never steps across one.
"""

from __future__ import annotations

import math

import numpy as np

from .filters import ar1_block

__all__ = ["track_half_angle", "on_track_share", "drop_share", "BallContact", "LEVELS"]

#: Steps of the drop between none and the full one.
LEVELS = 8


def track_half_angle(track_width: float, defect_diameter: float, ball_diameter: float) -> float:
    """lambda_w (rad): how far from the track's centre line the spall still touches.

    >>> round(track_half_angle(5e-4, 5.334e-4, 7.94e-3), 4)
    0.1305
    """
    return math.asin(min(1.0, (0.5 * track_width + 0.5 * defect_diameter)
                         / (0.5 * ball_diameter)))


def drop_share(latitude, track_width: float, defect_diameter: float, depth: float,
               ball_diameter: float) -> np.ndarray:
    """The drop at spall latitude(s) ``latitude`` (rad) over the full drop, in LEVELS steps.

    >>> drop_share(np.array([0.0, 0.06, 0.1, 0.12, 0.2]), 5e-4, 5.334e-4, 2.794e-4,
    ...            7.94e-3).tolist()
    [1.0, 1.0, 0.75, 0.375, 0.0]
    """
    from .defects import compression_drop

    r = 0.5 * ball_diameter
    half = 0.5 * defect_diameter
    y = np.maximum(0.0, r * np.sin(np.abs(latitude)) - 0.5 * track_width)
    half_chord_sq = np.maximum(half * half - y * y, 0.0)
    # compression_drop of the chord 2 sqrt(half_chord_sq), for every sample at once.
    sag = np.minimum(r - np.sqrt(r * r - half_chord_sq), depth)
    share = sag / compression_drop(defect_diameter, depth, ball_diameter)
    return np.maximum(np.ceil(share * LEVELS - 1e-9), 0.0) / LEVELS


def on_track_share(half_angle: float, offset: float, wander: float) -> float:
    """Stationary probability that ``|lambda| <= half_angle`` for lambda ~ N(offset, wander^2).

    >>> round(on_track_share(0.1, 0.0, 0.1), 4)    # one sigma either side
    0.6827
    >>> on_track_share(0.1, 0.5, 0.0), on_track_share(0.1, 0.05, 0.0)
    (0.0, 1.0)
    """
    if wander == 0.0:
        return 1.0 if abs(offset) <= half_angle else 0.0

    def phi(z):
        return 0.5 * math.erfc(-z / math.sqrt(2.0))

    return phi((half_angle - offset) / wander) - phi((-half_angle - offset) / wander)


class BallContact:
    """The on-track state of each wandering ball defect, sample by sample.

    Args:
        rows: for each ball-defect row of the kernel table, its identity (any
            hashable), its defect diameter and depth (m).
        track_width, ball_diameter: m.
        offset, wander, correlation_time: the process (rad, rad, s).
        rate: simulated samples per second (Hz).
        rng: the generator this process draws from (its own stream).
        previous: a BallContact whose rows of the same identity carry on from
            where they were (a defect that grows keeps its latitude).
    """

    def __init__(self, rows, track_width: float, ball_diameter: float, offset: float,
                 wander: float, correlation_time: float, rate: float,
                 rng: np.random.Generator, previous: "BallContact | None" = None):
        self.identities = [identity for identity, _, _ in rows]
        self.sizes = [(l, h) for _, l, h in rows]
        self.track_width, self.ball_diameter = float(track_width), float(ball_diameter)
        self.half_angles = np.array([track_half_angle(track_width, l, ball_diameter)
                                     for l, _ in self.sizes], dtype=np.float64)
        self.offset, self.wander = float(offset), float(wander)
        self.phi = math.exp(-1.0 / (rate * correlation_time))
        self._gain = self.wander * math.sqrt(1.0 - self.phi ** 2)
        self._rng = rng
        kept = dict(zip(previous.identities, previous.latitude)) if previous else {}
        self.latitude = np.array([kept[i] if i in kept else
                                  self.offset + self.wander * rng.standard_normal()
                                  for i in self.identities], dtype=np.float64)

    def shares(self) -> np.ndarray:
        """Each row's stationary share of time on the track."""
        return np.array([on_track_share(h, self.offset, self.wander) for h in self.half_angles])

    def depths(self, n: int) -> np.ndarray:
        """(n, rows): each row's drop over its full drop at the next ``n`` samples (0 = off
        the track), in LEVELS steps. Sample 0 is the current latitude; the state ends at n.
        """
        lat = self.latitudes(n)
        out = np.empty(lat.shape)
        for k, (l, h) in enumerate(self.sizes):
            out[:, k] = drop_share(lat[:, k], self.track_width, l, h, self.ball_diameter)
        return out

    def latitudes(self, n: int) -> np.ndarray:
        """(n, rows) latitudes (rad) at the next ``n`` samples; the state ends at sample n."""
        rows = len(self.identities)
        if rows == 0:
            return np.empty((n, 0))
        noise = self._rng.standard_normal((n, rows)) * self._gain
        # x[k+1] = phi x[k] + noise[k] on x = lambda - mu: lambda at samples 1 .. n.
        dev = ar1_block(self.phi, noise, self.phi * (self.latitude - self.offset))
        lat = np.vstack([self.latitude[None, :], self.offset + dev])
        self.latitude = lat[-1].copy()
        return lat[:-1]
