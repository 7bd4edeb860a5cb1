"""Filter designs kept on disk: scipy's numbers, without importing ``scipy.signal`` each time.

Importing ``scipy.signal`` takes some 0.9 s (scipy 1.17 loads ``scipy.stats``
and its array-API layers with it), more than the rest of a node's or a short
``simulate --record``'s start-up. The rig designs only a few filters, each from
a few numbers: the DAQ's anti-alias Butterworth, the mount resonance and the
IMU decimator's low-pass. :func:`designed` runs scipy's design the first time
for each, keeps the coefficients in a ``.npy`` file (float64, so exactly) and
reads them back in later processes, in some 0.1 ms.

A file is named by the design, its arguments to the bit, and the scipy and
numpy versions, so an upgrade designs again. One that does not load, or does
not have the shape the design has, or holds anything but finite numbers, is
designed again and replaced; a cache that cannot be written is passed over
(every process then designs for itself, as before). Files are written under a
temporary name and renamed, so processes starting together never see half of
one.

The cache lives beside the package's compiled code (``__pycache__``), or in
``$XDG_CACHE_HOME/bearing_sim_ros/designs`` (``~/.cache/...``) when the
package's directory is read-only, as numba's cache does.
"""

from __future__ import annotations

import hashlib
import os
import threading
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["designed", "cache_dir"]

#: Raised when the files' layout or naming changes, so that old files are not read.
FORMAT = 1


def cache_dir() -> Path:
    """Where the designs are kept (made when the first one is written)."""
    here = Path(__file__).resolve().parent
    if os.access(here, os.W_OK):
        return here / "__pycache__" / "designs"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "bearing_sim_ros" / "designs"


def _arg_text(value) -> str:
    """An argument as text that tells apart every float (``float.hex``) and every int."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    raise TypeError(f"designed: argument {value!r} is not a float or an int")


def _file(name: str, args: tuple) -> Path:
    import scipy      # its top level only (some 10 ms), for the version

    key = "|".join([str(FORMAT), name, *map(_arg_text, args), scipy.__version__,
                    np.__version__])
    return cache_dir() / f"{name}-{hashlib.sha256(key.encode()).hexdigest()[:20]}.npy"


def _read(path: Path, shape: tuple) -> np.ndarray | None:
    try:
        with open(path, "rb") as fh:
            array = np.lib.format.read_array(fh, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    if array.dtype != np.float64 or array.shape != shape or not np.all(np.isfinite(array)):
        return None
    return array


def _write(path: Path, array: np.ndarray) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.partial")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb") as fh:
            np.lib.format.write_array(fh, array, allow_pickle=False)
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass


def designed(name: str, args: tuple, design: Callable[[], np.ndarray],
             shape: tuple) -> np.ndarray:
    """``design()``'s coefficients (read-only float64 of ``shape``), from the cache if there.

    Args:
        name: what is designed (a file-name word, e.g. ``"antialias"``).
        args: the floats and ints the design depends on (Hz, counts), all of them:
            they name the file.
        design: makes the coefficients with scipy (called only on a miss).
        shape: the shape of what ``design`` returns; a file of another shape is
            designed again. A design of another shape, or not finite, is returned
            as it is and not kept.
    """
    path = _file(name, args)
    array = _read(path, shape)
    if array is None:
        array = np.array(design(), dtype=np.float64)
        if array.shape == shape and np.all(np.isfinite(array)):
            _write(path, array)
    array.setflags(write=False)
    return array
