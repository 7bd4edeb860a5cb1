"""IIR filtering of multi-channel blocks, compiled with numba.

``scipy.signal.sosfilt`` on a (samples, channels) block with ``axis=0`` moves
the axis, copies and dispatches per call; on the rig's blocks (960 samples by
4 or 16 channels) that overhead is most of its time. :func:`sosfilt_block`
does the same arithmetic (transposed direct form II, one section after
another, the same operations in the same order), so its output is scipy's to
the last bit on machines where neither fuses multiply-adds, and it runs over
all channels of a sample at once.

>>> import numpy as np
>>> from scipy import signal
>>> sos = signal.butter(4, 0.1, output="sos")
>>> x = np.random.default_rng(1).normal(size=(300, 3))
>>> zi = np.zeros((sos.shape[0], 2, 3))
>>> y = np.concatenate([sosfilt_block(sos, x[:100], zi), sosfilt_block(sos, x[100:], zi)])
>>> bool(np.allclose(y, signal.sosfilt(sos, x, axis=0), rtol=1e-12, atol=1e-15))
True
"""

from __future__ import annotations

import numpy as np

from .kernel import jit

__all__ = ["sosfilt_block", "ar1_block"]


@jit
def _sosfilt(sos, x, zi, y):
    n, channels = x.shape
    y[:] = x
    for k in range(sos.shape[0]):
        b0, b1, b2 = sos[k, 0], sos[k, 1], sos[k, 2]
        a1, a2 = sos[k, 4], sos[k, 5]
        z0 = zi[k, 0].copy()
        z1 = zi[k, 1].copy()
        for i in range(n):
            for j in range(channels):
                v = y[i, j]
                out = b0 * v + z0[j]
                z0[j] = b1 * v - a1 * out + z1[j]
                z1[j] = b2 * v - a2 * out
                y[i, j] = out
        zi[k, 0] = z0
        zi[k, 1] = z1


def sosfilt_block(sos: np.ndarray, x: np.ndarray, zi: np.ndarray) -> np.ndarray:
    """Filter each column of ``x`` (samples, channels) through ``sos``; ``zi`` carries on.

    Args:
        sos: second-order sections (sections, 6), normalised (a0 = 1), as
            ``scipy.signal.butter(..., output="sos")`` gives them.
        x: the block, one column per channel (any units; float64).
        zi: filter state (sections, 2, channels), scipy's layout for ``axis=0``;
            updated in place, so the next block continues where this one ended.

    Returns:
        The filtered block, a new (samples, channels) array.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or zi.shape != (sos.shape[0], 2, x.shape[1]):
        raise ValueError(f"sosfilt_block: x {x.shape} and zi {zi.shape} do not match "
                         f"{sos.shape[0]} sections")
    y = np.empty_like(x)
    _sosfilt(sos, x, zi, y)
    return y


@jit
def _ar1(phi, x, z, y):
    n, channels = x.shape
    for j in range(channels):
        zj = z[j]
        for i in range(n):
            out = x[i, j] + zj
            zj = phi * out
            y[i, j] = out
        z[j] = zj


def ar1_block(phi: float, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The first-order recursion ``y[k] = x[k] + phi y[k-1]`` down each column of ``x``.

    What ``scipy.signal.lfilter([1.0], [1.0, -phi], x, axis=0, zi=z[None, :])`` gives,
    to the last bit: lfilter's two operations per sample are ``y = z + 1.0 x`` and
    ``z = 0.0 x - (-phi) y``, and the terms in 0.0 and 1.0 change no nonzero number
    (test_filters compares the two). The rig's Gauss-Markov processes (cage slip,
    sensor drift, a ball spall's wander) run on it: a block of 3,840 samples then
    costs some 10 us instead of lfilter's 30, and a run never imports
    ``scipy.signal`` (some 0.9 s) for them.

    Args:
        phi: the pole (dimensionless, |phi| < 1 for a stable process).
        x: the driving block (samples, channels), float64.
        z: the state (channels,), ``phi`` times the last output (lfilter's ``zi``);
            updated in place, so the next block continues where this one ended.

    Returns:
        The outputs, a new (samples, channels) array.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or z.shape != (x.shape[1],):
        raise ValueError(f"ar1_block: x {x.shape} and z {z.shape} do not match")
    y = np.empty_like(x)
    _ar1(float(phi), x, z, y)
    return y
