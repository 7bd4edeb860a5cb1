"""Windows of a dataset's runs, for machine learning, without writing a loader.

:class:`WindowDataset` is map-style (``len`` and indexing), so a PyTorch
``DataLoader`` takes it as it is (the project does not import torch): item ``i``
is ``(x, labels)``, ``x`` a ``float32`` array shaped (C, L) (or (C, L/2) after
``fft`` or ``envelope``), ``labels`` a dict of the window's labels
(:data:`LABELS`). Windows are cut from each run at ``hop`` steps (default: the
length, so no two windows share a sample), from the channels named, and read
lazily: an NPZ run is memory-mapped (its members are stored, not compressed),
a MAT run is loaded and kept in a small cache, so iterating a dataset of any
size holds a few runs at a time.

Channels are named as the runs store them: ``right/accel`` (both axes, two
channels), ``right/accel.y`` (one axis), ``shaft/speed``; MAT runs (CWRU's
layout) hold ``right/accel.y`` and ``left/accel.y`` only.

Normalisation, per window and channel: ``none``, ``0-1`` (min to 0, max to 1),
``-1-1`` (min to -1, max to 1), ``mean-std`` (zero mean, unit standard
deviation); a constant channel becomes zeros under each. Transforms, after it: ``fft``
(|FFT|/L, the first L/2 bins), ``envelope`` (the squared envelope spectrum:
|FFT|/L of the squared magnitude of the analytic signal, mean removed, first L/2
bins), ``order`` (the window resampled at uniform shaft angle over the same
number of samples, from the run's ``shaft/angle`` if it has one, else from its
speed: what variable-speed work uses).
"""

from __future__ import annotations

import zipfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..rig.channels import CHANNEL_COLUMNS

__all__ = ["WindowDataset", "WindowError", "LABELS", "NORMALISATIONS", "TRANSFORMS",
           "PRESET_LENGTHS", "normalise", "transform", "open_dataset"]

NORMALISATIONS = ("none", "0-1", "-1-1", "mean-std")
TRANSFORMS = ("none", "fft", "envelope", "order")
PRESET_LENGTHS = (1024, 2048, 4096)
AXES = ("x", "y")
G = 9.80665
#: The labels of every window, from its run's manifest row (see docs/datasets.md).
LABELS = ("run_id", "split", "start_sample", "installation.seed", "fault.type",
          "fault.location", "faults", "fault.diameter_mm", "fault.start_angle", "fault.onset_s",
          "speed_rad_s", "sample_rate_hz", "f_r_hz", "ftf_hz", "bpfo_hz", "bpfi_hz",
          "two_bsf_hz", "domain")


class WindowError(ValueError):
    """A window request that cannot be met: the message names what and what is allowed."""


def normalise(w: np.ndarray, how: str) -> np.ndarray:
    """``w`` (C, L) normalised per channel (see the module docstring)."""
    if how == "none":
        return w
    if how == "mean-std":
        w = w - w.mean(axis=1, keepdims=True)
        sd = w.std(axis=1, keepdims=True)
        return np.divide(w, sd, out=np.zeros_like(w), where=sd > 0)
    lo, hi = w.min(axis=1, keepdims=True), w.max(axis=1, keepdims=True)
    span = hi - lo
    unit = np.divide(w - lo, span, out=np.zeros_like(w), where=span > 0)
    if how == "0-1":
        return unit
    if how == "-1-1":
        return np.where(span > 0, 2.0 * unit - 1.0, 0.0)
    raise WindowError(f"normalise = {how!r}: one of {', '.join(NORMALISATIONS)}")


def transform(w: np.ndarray, how: str, angle: np.ndarray | None = None) -> np.ndarray:
    """``w`` (C, L) transformed (``angle``: the shaft angle of each sample, for ``order``)."""
    n = w.shape[1]
    if how == "none":
        return w
    if how == "fft":
        return np.abs(np.fft.rfft(w, axis=1))[:, :n // 2] / n
    if how == "envelope":
        from scipy import signal

        env = np.abs(signal.hilbert(w, axis=1)) ** 2
        env -= env.mean(axis=1, keepdims=True)
        return np.abs(np.fft.rfft(env, axis=1))[:, :n // 2] / n
    if how == "order":
        if angle is None:
            raise WindowError("transform = 'order' needs the shaft angle (shaft/angle) or "
                              "speed of the run")
        uniform = np.linspace(angle[0], angle[-1], n)
        return np.stack([np.interp(uniform, angle, c) for c in w])
    raise WindowError(f"transform = {how!r}: one of {', '.join(TRANSFORMS)}")


def _npz_arrays(path: str) -> dict:
    """Every member of a stored (uncompressed) ``.npz``, memory-mapped; compressed ones
    are read."""
    out = {}
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
    with open(path, "rb") as fh:
        for info in infos:
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if info.compress_type != zipfile.ZIP_STORED:
                with zipfile.ZipFile(path) as z, z.open(info) as member:
                    out[name] = np.lib.format.read_array(member, allow_pickle=False)
                continue
            fh.seek(info.header_offset)
            local = fh.read(30)
            start = info.header_offset + 30 + int.from_bytes(local[26:28], "little") \
                + int.from_bytes(local[28:30], "little")
            fh.seek(start)
            version = np.lib.format.read_magic(fh)
            read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                    else np.lib.format.read_array_header_2_0)
            shape, fortran, dtype = read(fh)
            if dtype.hasobject:
                continue
            out[name] = np.memmap(path, dtype=dtype, mode="r", offset=fh.tell(), shape=shape,
                                  order="F" if fortran else "C")
    return out


def _channel_columns(name: str) -> tuple[str, list[int]]:
    """(stored channel, its columns) of a channel name (``right/accel``, ``right/accel.y``)."""
    base, _, axis = name.partition(".")
    if base not in CHANNEL_COLUMNS or base == "t":
        raise WindowError(f"channel {name!r}: not a channel of a run; one of "
                          f"{', '.join(sorted(c for c in CHANNEL_COLUMNS if c != 't'))}, "
                          "with .x or .y for one axis")
    cols = CHANNEL_COLUMNS[base]
    names = AXES[:cols] if cols else ("",)
    if not axis:
        return base, list(range(cols)) if cols else [-1]
    if not cols or axis not in names:
        raise WindowError(f"channel {name!r}: {base} has "
                          + (f"the axes {', '.join(names)}" if cols else "no axes"))
    return base, [names.index(axis)]


@dataclass(frozen=True)
class _Run:
    row: dict
    path: str
    n: int                  # samples


class WindowDataset:
    """The windows of a finished dataset (map-style: ``len(ds)``, ``ds[i] -> (x, labels)``).

    Args:
        directory: a dataset made by ``bearing-sim dataset``.
        length: samples per window (1024, 2048 and 4096 are the presets; any >= 16).
        hop: samples between window starts (default ``length``: no overlap).
        channels: channel names (default ``right/accel.y``, the drive-end sensor).
        split: keep the windows of this split only (``train``, ``val``, ``test``; the
            design's split unless ``rule`` gives another).
        rule: a :class:`~.splits.SplitRule` assigning runs to splits (default: the design's).
        normalise, transform: see the module docstring.
        cache: how many MAT runs to keep loaded.
    """

    def __init__(self, directory, length: int = 1024, hop: int | None = None,
                 channels=("right/accel.y",), split: str | None = None, rule=None,
                 normalise: str = "none", transform: str = "none", cache: int = 4):
        from .splits import assign

        self.directory = Path(directory)
        if not isinstance(length, (int, np.integer)) or length < 16:
            raise WindowError(f"length = {length!r}: a whole number of samples >= 16")
        hop = length if hop is None else hop
        if not isinstance(hop, (int, np.integer)) or hop < 1:
            raise WindowError(f"hop = {hop!r}: a whole number of samples >= 1")
        if normalise not in NORMALISATIONS:
            raise WindowError(f"normalise = {normalise!r}: one of {', '.join(NORMALISATIONS)}")
        if transform not in TRANSFORMS:
            raise WindowError(f"transform = {transform!r}: one of {', '.join(TRANSFORMS)}")
        if isinstance(channels, str):
            channels = (channels,)
        self.channels = tuple(channels)
        self._columns = [_channel_columns(c) for c in self.channels]
        self.length, self.hop = int(length), int(hop)
        self.normalisation, self.transformation = normalise, transform
        rows = read_manifest(self.directory)
        self.rule = rule
        leaky = rule is not None and rule.leaky
        splits = [r["split"] for r in rows] if rule is None or leaky else assign(rows, rule)
        self.runs: list[_Run] = []
        starts: list[tuple[int, int]] = []
        too_short = []
        for row, s in zip(rows, splits):
            if row.get("status") != "ok":
                continue
            row = {**row, "split": s}
            if split is not None and s != split and not leaky:
                continue
            n = int(row["samples"])
            if n < self.length:
                too_short.append(row["run_id"])
                continue
            k = len(self.runs)
            self.runs.append(_Run(row, str(self.directory / row["file"]), n))
            starts += [(k, s0) for s0 in range(0, n - self.length + 1, self.hop)]
        if too_short:
            n = int(next(r for r in rows if r["run_id"] == too_short[0])["samples"])
            raise WindowError(f"length = {self.length}: longer than run {too_short[0]} of "
                              f"{self.directory} ({n} samples; {len(too_short)} runs of "
                              f"{split or 'the dataset'} are shorter); choose a shorter window or a longer duration")
        self._index = np.array(starts, dtype=np.int64).reshape(-1, 2)
        self._window_split = None
        if leaky:           # windows, not runs, drawn into splits: for comparison only
            self._window_split = rule.window_splits(len(self._index))
            if split is not None:
                self._index = self._index[self._window_split == split]
                self._window_split = self._window_split[self._window_split == split]
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = max(1, int(cache))
        if self.runs:
            self._arrays(0)               # a bad first run is found now, not in a worker

    def __len__(self) -> int:
        return int(self._index.shape[0])

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if not -len(self) <= i < len(self):
            raise IndexError(f"window {i} of {len(self)}")
        k, s0 = (int(v) for v in self._index[i])
        run = self.runs[k]
        arrays = self._arrays(k)
        rows = []
        for base, cols in self._columns:
            a = arrays[base]
            seg = np.asarray(a[s0:s0 + self.length], dtype=np.float64)
            rows += [seg] if cols == [-1] else [seg[:, c] for c in cols]
        x = np.stack(rows)
        angle = None
        if self.transformation == "order":
            angle = self._angle(arrays, run, s0)
        x = transform(normalise(x, self.normalisation), self.transformation, angle)
        where = str(self._window_split[i]) if self._window_split is not None else None
        return x.astype(np.float32), self.labels(k, s0, where)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def window(self, i) -> tuple[str, int]:
        """(run id, start sample) of window ``i``."""
        k, s0 = (int(v) for v in self._index[i])
        return self.runs[k].row["run_id"], s0

    def labels(self, k: int, s0: int, split: str | None = None) -> dict:
        """The labels of the window of run ``k`` from sample ``s0`` (``split``: the
        window's own split, under the leaky rule; else its run's)."""
        row = self.runs[k].row
        fs = float(row["sample_rate_hz"])
        speed = float(row["speed_rad_s"])
        end = float(row.get("speed_end_rad_s", speed))
        duration = float(row["samples"]) / fs
        mid = (s0 + self.length / 2) / fs
        if end != speed and duration > 0:        # a ramp: the speed at the window's middle
            speed = speed + (end - speed) * min(mid / duration, 1.0)
        scale = speed / float(row["speed_rad_s"]) if float(row["speed_rad_s"]) else 1.0
        kind = row.get("label", row.get("fault.type", "none")) or "none"
        onset = float(row.get("onset_s", -1.0))
        where = split or row["split"]
        return {
            "run_id": row["run_id"], "split": where, "start_sample": int(s0),
            "installation.seed": int(row.get("installation.seed", -1)),
            "fault.type": kind,
            "fault.location": row.get("fault_bearing", "") or "",
            "faults": str(row.get("faults", "") or ""),
            "fault.diameter_mm": 1000.0 * float(row.get("fault_diameter_m", 0.0) or 0.0),
            "fault.start_angle": float(row.get("fault.start_angle", 0.0) or 0.0),
            "fault.onset_s": onset,
            "fault.present": bool(kind != "none" and (onset < 0 or mid >= onset)),
            "speed_rad_s": speed, "sample_rate_hz": fs,
            **{c: float(row[c]) * scale for c in ("f_r_hz", "ftf_hz", "bpfo_hz", "bpfi_hz",
                                                   "two_bsf_hz")},
            "domain": str(row.get("domain", row.get("scenario", "")) or ""),
        }

    def _angle(self, arrays, run, s0):
        n = self.length
        if "shaft/angle" in arrays:
            return np.asarray(arrays["shaft/angle"][s0:s0 + n], dtype=float)
        fs = float(run.row["sample_rate_hz"])
        if "shaft/speed" in arrays:
            w = np.asarray(arrays["shaft/speed"][s0:s0 + n], dtype=float)
            return np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) / fs)])
        return float(run.row["speed_rad_s"]) * np.arange(n) / fs

    def _arrays(self, k: int) -> dict:
        if k in self._cache:
            self._cache.move_to_end(k)
            return self._cache[k]
        run = self.runs[k]
        arrays = _load_run(run.path)
        missing = [b for b, _ in self._columns if b not in arrays]
        if missing:
            have = ", ".join(sorted(a for a in arrays if a in CHANNEL_COLUMNS and a != "t"))
            raise WindowError(f"{run.path}: has no channel {missing[0]!r} (it holds {have}); "
                              "make the dataset with that channel in its design's channels")
        self._cache[k] = arrays
        while len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return arrays


def _load_run(path: str) -> dict:
    from .. import __version__

    if path.endswith(".npz"):
        try:
            arrays = _npz_arrays(path)
        except (OSError, zipfile.BadZipFile, ValueError) as exc:
            raise WindowError(f"{path}: not a readable run ({exc})") from None
        made = str(np.asarray(arrays.get("version", "")).reshape(-1)[0]) \
            if "version" in arrays else ""
        if made and made.split(".")[:2] != __version__.split(".")[:2]:
            raise WindowError(f"{path}: made by bearing_sim_ros {made}, this is {__version__}; "
                              "make the dataset again with this version")
        return arrays
    from scipy.io import loadmat

    try:
        data = loadmat(path)
    except (OSError, ValueError, TypeError) as exc:
        raise WindowError(f"{path}: not a readable run ({exc})") from None
    out = {}
    for key, value in data.items():
        if key.endswith("_DE_time"):
            out["right/accel"] = np.column_stack([np.zeros(value.size), value.reshape(-1) * G])
        elif key.endswith("_FE_time"):
            out["left/accel"] = np.column_stack([np.zeros(value.size), value.reshape(-1) * G])
    return out


def read_manifest(directory) -> list[dict]:
    """The dataset's manifest rows; WindowError with one line if it is not a dataset."""
    directory = Path(directory)
    path = directory / "manifest.parquet"
    if not path.is_file():
        raise WindowError(f"{directory}: no manifest.parquet; a dataset made by "
                          "`bearing-sim dataset DESIGN --out DIR` has one")
    import pyarrow.parquet as pq

    try:
        rows = pq.read_table(path).to_pylist()
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several kinds
        raise WindowError(f"{path}: not a readable manifest ({exc})") from None
    need = {"run_id", "file", "status", "split", "samples", "sample_rate_hz", "speed_rad_s"}
    if rows and not need <= set(rows[0]):
        raise WindowError(f"{path}: lacks the columns {', '.join(sorted(need - set(rows[0])))}"
                          ": made by another version; make the dataset again")
    return rows


def open_dataset(directory, **kwargs) -> WindowDataset:
    """:class:`WindowDataset` of ``directory`` (keyword arguments as the class takes)."""
    return WindowDataset(directory, **kwargs)

