"""Run files written block by block, with bounded memory, atomically and reproducibly.

A run's channels arrive one block at a time. :class:`ChannelSpool` appends
each channel's rows to a raw ``.npy`` file of its own (the header is written
first, since the run's length is known), so memory holds one block, never the
run. :func:`write_npz` then streams the spooled files into an ``.npz`` (the
uncompressed zip ``numpy.savez`` writes, readable by ``numpy.load``), and
:func:`write_mat` into a MATLAB v5 file in the CWRU layout. Both write to a
hidden temporary name beside the target and rename it into place, so an
interrupted run never leaves a partial file under the real name.

Files are bit-identical for identical inputs: zip members carry a fixed date,
and the MAT header's creation text (which scipy fills with the time of day) is
replaced by a fixed one.

No HDF5 or Zarr: the formats users asked for are NPZ and CWRU's MAT, numpy
writes ``.npy`` members sequentially, and a spool of raw arrays is all the
chunking a run of known length needs.
"""

from __future__ import annotations

import io
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

__all__ = ["ChannelSpool", "write_npz", "write_mat", "ZIP_DATE", "G"]

ZIP_DATE = (1980, 1, 1, 0, 0, 0)   # the earliest zip date: no wall clock in the file
G = 9.80665                        # m/s^2 per g
COPY_CHUNK = 1 << 20               # bytes per copy step


class ChannelSpool:
    """Append-only per-channel ``.npy`` files for a run of ``n_samples`` rows.

    Args:
        directory: where the spool files go (a fresh temporary directory is made
            inside it, on the same file system as the final file).
        n_samples: rows every channel will have.
        channels: names to keep; others given to :meth:`append` are ignored.
    """

    def __init__(self, directory, n_samples: int, channels):
        self.n = int(n_samples)
        self.channels = tuple(channels)
        self.dir = Path(tempfile.mkdtemp(prefix=".spool-", dir=directory))
        self._files: dict[str, io.BufferedWriter] = {}
        self._rows: dict[str, int] = {}

    def path(self, name: str) -> Path:
        return self.dir / (name.replace("/", "__") + ".npy")

    def append(self, arrays: dict) -> None:
        """Append one block of rows per channel (arrays of shape (m,) or (m, k))."""
        for name in self.channels:
            a = np.ascontiguousarray(arrays[name], dtype="<f8")
            fh = self._files.get(name)
            if fh is None:
                fh = open(self.path(name), "wb")
                shape = (self.n,) + a.shape[1:]
                np.lib.format.write_array_header_1_0(
                    fh, {"descr": "<f8", "fortran_order": False, "shape": shape})
                self._files[name] = fh
                self._rows[name] = 0
            if self._rows[name] + a.shape[0] > self.n:
                raise ValueError(f"{name}: more than the {self.n} rows announced")
            fh.write(a.data)
            self._rows[name] += a.shape[0]

    def finish(self) -> None:
        """Close every spool file; each must hold exactly ``n_samples`` rows."""
        for name, fh in self._files.items():
            fh.close()
            if self._rows[name] != self.n:
                raise ValueError(f"{name}: {self._rows[name]} rows written, {self.n} announced")
        missing = [c for c in self.channels if c not in self._files]
        if missing:
            raise ValueError(f"no data for {', '.join(missing)}")

    def load(self, name: str) -> np.ndarray:
        """A spooled channel, memory-mapped read-only."""
        return np.load(self.path(name), mmap_mode="r")

    def discard(self) -> None:
        for fh in self._files.values():
            fh.close()
        shutil.rmtree(self.dir, ignore_errors=True)


def _atomic(path: Path, write) -> None:
    """``write(tmp)`` then rename onto ``path``; the temporary is removed on any failure."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _member(zf: zipfile.ZipFile, name: str) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(f"{name}.npy", date_time=ZIP_DATE)
    info.compress_type = zipfile.ZIP_STORED
    info.external_attr = 0o644 << 16
    return info


def write_npz(path, spool: ChannelSpool, extras: dict | None = None) -> None:
    """Stream the spooled channels (and small ``extras`` arrays) into ``path`` (.npz)."""
    def write(tmp):
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name in spool.channels:
                with zf.open(_member(zf, name), "w", force_zip64=True) as dst, \
                        open(spool.path(name), "rb") as src:
                    shutil.copyfileobj(src, dst, COPY_CHUNK)
            for name, value in (extras or {}).items():
                buf = io.BytesIO()
                np.lib.format.write_array(buf, np.asanyarray(value), allow_pickle=False)
                zf.writestr(_member(zf, name), buf.getvalue())
    _atomic(Path(path), write)


def write_mat(path, run_number: int, drive_end: np.ndarray, fan_end: np.ndarray,
              rpm: float, header: str) -> None:
    """A MATLAB v5 file in the CWRU layout: ``X<nnn>_DE_time``, ``X<nnn>_FE_time``, ``X<nnn>RPM``.

    The time series are columns (N x 1), as in CWRU's files; units are the
    caller's (the dataset engine writes g). scipy holds one array at a time
    while it writes, so a MAT run costs one channel in memory; NPZ costs none.
    """
    from scipy.io import savemat

    tag = f"X{run_number:03d}"
    data = {f"{tag}_DE_time": np.asarray(drive_end, dtype=float).reshape(-1, 1),
            f"{tag}_FE_time": np.asarray(fan_end, dtype=float).reshape(-1, 1),
            f"{tag}RPM": np.array([[float(rpm)]])}

    def write(tmp):
        with open(tmp, "wb") as fh:
            savemat(fh, data, format="5", do_compression=False, oned_as="column")
        # The first 116 bytes are descriptive text with the time of day in it.
        text = header.encode("ascii", "replace")[:116].ljust(116, b" ")
        with open(tmp, "r+b") as fh:
            fh.write(text)
    _atomic(Path(path), write)
