"""Run files written block by block, with bounded memory, atomically and reproducibly.

A run's channels arrive one block at a time. :class:`NpzWriter` writes them
straight into an ``.npz`` (a stored zip, as ``numpy.savez`` makes): every
member's span is reserved up front, since the run's length is known, so
memory holds one block and the data are written once. For CWRU's MAT layout,
:class:`ChannelSpool` appends each channel to a raw ``.npy`` of its own and
:func:`write_mat` hands those to scipy. Every file is written under a hidden
temporary name beside the target and renamed into place, so an interrupted
run never leaves a partial file under the real name.

Files are bit-identical for identical inputs: zip members carry a fixed date,
and the MAT header's creation text (which scipy fills with the time of day) is
replaced by a fixed one.

No HDF5 or Zarr: the formats users asked for are NPZ and CWRU's MAT, and a
zip of stored ``.npy`` members with reserved spans is all the chunking a run of
known length needs.
"""

from __future__ import annotations

import functools
import hashlib
import io
import math
import os
import shutil
import struct
import tempfile
import zlib
from pathlib import Path

import numpy as np

__all__ = ["ChannelSpool", "NpzWriter", "write_mat", "write_atomically", "write_bytes",
           "write_record", "G"]

G = 9.80665                        # m/s^2 per g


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


def write_atomically(path: Path, write) -> None:
    """``write(tmp)`` then rename onto ``path``; the temporary is removed on any failure."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        _remove(tmp)
        raise


def write_bytes(path, data: bytes) -> None:
    """``data`` into a new file at ``path`` (mode 0o644 less the umask): the few system
    calls ``Path.write_bytes`` makes, without its layers (a run's sidecar is written so)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        _write_all(fd, data)
    finally:
        os.close(fd)


def write_record(path, data: bytes) -> None:
    """``data`` into ``path`` in place, removed again if the write fails: for a file whose
    reader refuses any torn copy, such as a run's sidecar (a JSON object, which no strict
    prefix of is: ``resumable`` then makes the run again). The rename that
    :func:`write_atomically` adds would cost a dataset run some 40 us more."""
    try:
        write_bytes(path, data)
    except BaseException:
        _remove(path)
        raise


def _remove(path) -> None:
    """``path`` unlinked if it is there."""
    try:
        os.unlink(path)
    except FileNotFoundError:
        pass


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


_LOCAL = struct.Struct("<IHHHHHIIIHH")          # local file header, fixed part
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")   # central directory header, fixed part
_ZIP64_LOCAL = struct.Struct("<HHQQ")            # zip64 extra: sizes
_ZIP64_CENTRAL = struct.Struct("<HHQQQ")         # zip64 extra: sizes and header offset
_ZIP64_END = struct.Struct("<IQHHIIQQQQ")
_ZIP64_LOCATOR = struct.Struct("<IIQI")
_END = struct.Struct("<IHHHHIIH")
_DOS_DATE = (1 << 5) | 1                         # 1980-01-01, time 00:00
_FULL = 0xFFFFFFFF


class NpzWriter:
    """An ``.npz`` written in place, block by block: every member's size is known up front.

    ``numpy.savez`` writes one member after another, so a run whose channels
    arrive together would have to be spooled and copied. Here each ``.npy``
    member's span (zip header, ``.npy`` header, data) is laid out at once, and
    every block is written straight into its members' spans (``os.pwrite``),
    the CRC-32 accumulating as it goes; :meth:`finish` writes each member's
    headers with its CRC, adds small extra arrays and writes the zip64 central
    directory. The result is a plain
    stored zip (``numpy.load``, ``zipfile`` and ``unzip`` read it), written
    under a temporary name and renamed into place, with fixed dates so that
    equal data give equal bytes. Halves the disk traffic of the spool-and-copy
    path, and needs no second copy of the run anywhere.

    Args:
        path: the final ``.npz`` (``self.path``, as a string).
        n_samples: rows of every channel.
        columns: channel name -> columns (0 for a 1-D channel).
        tmp_dir: where the partial file is written (default: beside ``path``).

    After :meth:`finish`, ``sha256`` holds the SHA-256 of the file's bytes (hex),
    read back through the open file before it is closed and renamed.
    """

    def __init__(self, path, n_samples: int, columns: dict, tmp_dir=None):
        self.path = path = os.fspath(path)
        # The partial file lives beside the target, or in ``tmp_dir`` (same file system),
        # so that a killed writer leaves nothing in the target's directory. Plain strings:
        # pathlib's objects cost a dataset run some 10 us.
        head, name = os.path.split(path)
        self.tmp = os.path.join(os.fspath(tmp_dir) if tmp_dir else head, f".{name}.partial")
        self.n = int(n_samples)
        self.sha256 = ""
        self._placed = False           # renamed into place: nothing left to discard
        self.fd = os.open(self.tmp, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o644)
        self.members: list[dict] = []
        self._by_name: dict[str, dict] = {}
        offset = 0
        try:
            for name, cols in columns.items():
                shape = (self.n,) if cols == 0 else (self.n, cols)
                header = _npy_head("<f8", shape)
                m = {"name": f"{name}.npy".encode(), "offset": offset, "header": header,
                     "size": len(header) + 8 * math.prod(shape), "written": 0,
                     "crc": zlib.crc32(header)}
                # The headers go in with their CRCs at finish(); their length is known.
                m["data"] = offset + len(self._local(m, crc=0))
                offset = m["data"] + m["size"]
                self.members.append(m)
                self._by_name[name] = m
            os.ftruncate(self.fd, offset)      # the spans exist; blocks fill them in
        except BaseException:
            self.discard()
            raise
        self.end = offset

    @staticmethod
    def _local(m: dict, crc: int) -> bytes:
        extra = _ZIP64_LOCAL.pack(1, 16, m["size"], m["size"])
        return _LOCAL.pack(0x04034B50, 45, 0, 0, 0, _DOS_DATE, crc, _FULL, _FULL,
                           len(m["name"]), len(extra)) + m["name"] + extra

    def append(self, arrays: dict) -> None:
        """Write the next rows of every channel (arrays of shape (m,) or (m, k))."""
        for name, m in self._by_name.items():
            data = np.ascontiguousarray(arrays[name], dtype="<f8").data
            pos = len(m["header"]) + m["written"]
            if pos + data.nbytes > m["size"]:
                raise ValueError(f"{name}: more than the {self.n} rows announced")
            os.pwrite(self.fd, data, m["data"] + pos)
            m["crc"] = zlib.crc32(data, m["crc"])
            m["written"] += data.nbytes

    def finish(self, extras: dict | None = None) -> None:
        """Close the zip (with ``extras``, small arrays) and rename it into place."""
        try:
            for m in self.members:
                if len(m["header"]) + m["written"] != m["size"]:
                    raise ValueError(f"{m['name'].decode()}: {m['written'] // 8} values written"
                                     f", {(m['size'] - len(m['header'])) // 8} announced")
                _pwrite_all(self.fd, self._local(m, m["crc"]) + m["header"], m["offset"])
            # The extras, the central directory and its end follow the data: one write.
            pos = self.end
            parts = []
            for name, value in (extras or {}).items():
                body = _npy_bytes(np.asanyarray(value))
                m = {"name": f"{name}.npy".encode(), "offset": pos, "size": len(body),
                     "crc": zlib.crc32(body)}
                local = self._local(m, m["crc"])
                parts += (local, body)
                pos += len(local) + len(body)
                self.members.append(m)
            central = b"".join(
                _CENTRAL.pack(0x02014B50, 45 | (3 << 8), 45, 0, 0, 0, _DOS_DATE, m["crc"],
                              _FULL, _FULL, len(m["name"]), 28, 0, 0, 0, 0o644 << 16, _FULL)
                + m["name"] + _ZIP64_CENTRAL.pack(1, 24, m["size"], m["size"], m["offset"])
                for m in self.members)
            count = len(self.members)
            tail = (_ZIP64_END.pack(0x06064B50, 44, 45, 45, 0, 0, count, count, len(central),
                                    pos)
                    + _ZIP64_LOCATOR.pack(0x07064B50, 0, pos + len(central), 1)
                    + _END.pack(0x06054B50, 0, 0, min(count, 0xFFFF), min(count, 0xFFFF),
                                min(len(central), _FULL), _FULL, 0))
            parts += (central, tail)
            _pwrite_all(self.fd, b"".join(parts), self.end)
            # The file ends where that write did: nothing was ever written past
            # ``self.end`` before it (append checks every span).
            digest = hashlib.sha256()
            offset = 0
            while chunk := os.pread(self.fd, 1 << 20, offset):
                digest.update(chunk)
                offset += len(chunk)
            os.close(self.fd)
            self.fd = -1
            os.replace(self.tmp, self.path)
            self._placed = True
            self.sha256 = digest.hexdigest()
        finally:
            self.discard()

    def discard(self) -> None:
        """Drop the partial file (after finish, nothing is left to drop)."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1
        if not self._placed:
            _remove(self.tmp)


def _pwrite_all(fd: int, data: bytes, offset: int) -> None:
    """``os.pwrite`` until every byte of ``data`` is written at ``offset``."""
    view = memoryview(data)
    while view:
        done = os.pwrite(fd, view, offset)
        view = view[done:]
        offset += done


def _npy_bytes(array: np.ndarray) -> bytes:
    """What ``numpy.lib.format.write_array`` writes for ``array`` (never pickled): its
    header, kept per dtype and shape, then the data in C order. Anything else than a
    plain dtype in C order (objects, records, a Fortran-ordered array) goes through
    ``write_array`` itself."""
    kind = array.dtype
    if kind.names is not None or kind.subdtype is not None or kind.hasobject or \
            array.flags.fnc:
        buf = io.BytesIO()
        np.lib.format.write_array(buf, array, allow_pickle=False)   # objects: refused
        return buf.getvalue()
    return _npy_head(array.dtype.str, array.shape) + array.tobytes("C")


@functools.lru_cache(maxsize=256)
def _npy_head(descr: str, shape: tuple) -> bytes:
    """The ``.npy`` header numpy writes for an array of ``descr`` and ``shape`` (its own
    choice of format version): the first write of ``write_array`` for a (broadcast,
    so never allocated) zero array of that kind, the rest thrown away."""
    writes: list[bytes] = []

    class _First:
        def write(self, data):
            if not writes:
                writes.append(bytes(data))
            return len(data)

    zero = np.broadcast_to(np.zeros((), dtype=np.dtype(descr)), shape)
    np.lib.format.write_array(_First(), zero, allow_pickle=False)
    return writes[0]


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
    write_atomically(Path(path), write)
