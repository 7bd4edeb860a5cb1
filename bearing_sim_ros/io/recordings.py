"""Real vibration recordings read in: CWRU's ``.mat`` files as published, and a plain
format for a user's own machine.

A :class:`Recording` is what a detector or a calibration needs from a real record:
the accelerometer signal in m/s², its sample rate, the shaft speed, the bearing's
geometry, and the label (fault type, size, position, load) where it is known.

*CWRU.* The Case Western Reserve University Bearing Data Center names its files
``12k_Drive_End_IR007_0_105.mat`` (12 kHz, drive end, inner race, 0.007 in, 0 hp,
record 105), ``48k_Drive_End_OR021@3_0_250.mat`` (outer race at 3 o'clock) and
``normal_0_97.mat`` (a healthy baseline, sampled at 48 kHz). A file holds
``X105_DE_time`` (drive end, g), maybe ``X105_FE_time`` and ``X105_BA_time``, and
``X105RPM`` (the measured speed). The label comes from the name, the speed from
the file, the sample rate from the set. Quirks of the originals are handled:
CWRU's ``174.mat`` holds ``X173_*`` (a file with variables of one other number
is read with a note), the numbers are zero-padded (``X097``), and a record with
no RPM variable takes the nominal speed of its load. The bearings are SKF
6205-2RS JEM (drive end) and 6203-2RS JEM (fan end), with CWRU's published
dimensions.

*Your own.* ``.npz`` (an array ``signal``, or ``accel``), ``.csv`` (one column, or
the column named ``channel``) or ``.wav`` (one channel), with the sample rate, the
shaft speed and the bearing's geometry given by the caller
(:func:`read_recording`); values in m/s² unless ``units="g"``.

Every problem is one :class:`RecordingError` naming the file and what is wrong:
a name that follows no pattern, missing or ambiguous variables, a file that is
not a MAT file or is truncated, NaN or infinite samples, a record too short, or a
sample rate that does not fit.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Recording", "RecordingError", "BearingGeometry", "read_cwru", "read_recording",
           "read_directory", "CWRU_BEARINGS", "G"]

G = 9.80665                 # m/s² per g
INCH = 0.0254               # m

#: The bearings of CWRU's test rig (their published dimensions).
CWRU_BEARINGS = {
    "drive": dict(pitch_diameter=1.537 * INCH, ball_diameter=0.3126 * INCH, ball_count=9),
    "fan": dict(pitch_diameter=1.122 * INCH, ball_diameter=0.2656 * INCH, ball_count=9),
}
#: CWRU's nominal speeds by motor load (hp), rpm: for a record with no RPM variable.
NOMINAL_RPM = {0: 1797.0, 1: 1772.0, 2: 1750.0, 3: 1730.0}
#: Where CWRU put the outer-race defect, relative to the load zone (6 o'clock).
POSITIONS = {"3": "orthogonal", "6": "centred", "12": "opposite"}
KINDS = {"IR": "inner", "OR": "outer", "B": "ball"}
MIN_SECONDS = 0.5

_FAULT_NAME = re.compile(
    r"(?P<rate>12|48)k_(?P<end>Drive|Fan)_End_(?P<kind>IR|OR|B)(?P<size>\d{3})"
    r"(?:@(?P<position>3|6|12))?_(?P<load>[0-3])_(?P<number>\d+)\.mat\Z", re.IGNORECASE)
_NORMAL_NAME = re.compile(r"normal_(?P<load>[0-3])_(?P<number>\d+)\.mat\Z", re.IGNORECASE)
_VARIABLE = re.compile(r"X(?P<number>\d+)_(?P<channel>DE|FE|BA)_time\Z")


class RecordingError(ValueError):
    """A recording that cannot be read: the message names the file and the problem."""


@dataclass(frozen=True)
class BearingGeometry:
    """The bearing a recording was taken on (m), for its characteristic frequencies."""

    pitch_diameter: float
    ball_diameter: float
    ball_count: int
    contact_angle: float = 0.0

    def __post_init__(self):
        if not (self.pitch_diameter > self.ball_diameter > 0 and self.ball_count >= 1
                and math.isfinite(self.pitch_diameter) and 0 <= self.contact_angle < math.pi / 2):
            raise RecordingError(f"bearing geometry {self}: needs pitch_diameter > "
                                 "ball_diameter > 0 m, ball_count >= 1 and a contact angle in "
                                 "[0, pi/2) rad")


@dataclass(frozen=True)
class Recording:
    """One real record: the signal, where and how it was taken, and its label."""

    path: str
    signal: np.ndarray = field(repr=False)   # m/s², one channel
    sample_rate: float                        # Hz
    speed: float                              # rad/s (shaft)
    bearing: BearingGeometry
    fault: str = "none"                       # none, inner, outer, ball; "" = unknown
    diameter: float = 0.0                     # m (0 for none)
    position: str = ""                        # outer race: centred, orthogonal, opposite
    load: float | None = None                 # motor load, hp
    channel: str = "DE"                       # DE (drive end), FE (fan end), BA (base)
    note: str = ""                            # a quirk of the file that was handled

    @property
    def duration(self) -> float:
        return self.signal.size / self.sample_rate

    @property
    def rpm(self) -> float:
        return self.speed * 60.0 / (2.0 * math.pi)

    @property
    def label(self) -> str:
        """``inner 0.007 in``, ``none``: the class a benchmark counts it in."""
        if self.fault in ("none", ""):
            return self.fault or "unknown"
        return f"{self.fault} {self.diameter / INCH:.3f} in"


def _check_signal(path, x, sample_rate: float) -> np.ndarray:
    x = np.asarray(x, dtype=float).reshape(-1)
    if not (math.isfinite(sample_rate) and 1000.0 <= sample_rate <= 1e6):
        raise RecordingError(f"{path}: sample rate {sample_rate!r} Hz: must be 1 kHz to 1 MHz")
    if x.size < MIN_SECONDS * sample_rate:
        raise RecordingError(f"{path}: {x.size} samples ({x.size / sample_rate:.3f} s at "
                             f"{sample_rate:g} Hz): a record needs at least {MIN_SECONDS:g} s")
    bad = np.count_nonzero(~np.isfinite(x))
    if bad:
        raise RecordingError(f"{path}: {bad} of {x.size} samples are NaN or infinite")
    if not np.any(x):
        raise RecordingError(f"{path}: every sample is zero")
    return np.ascontiguousarray(x)


def parse_cwru_name(name: str) -> dict:
    """The label in a CWRU file name; RecordingError if it follows neither pattern.

    >>> parse_cwru_name("48k_Drive_End_OR021@3_0_250.mat")["position"]
    'orthogonal'
    """
    m = _FAULT_NAME.match(name)
    if m:
        kind = KINDS[m["kind"].upper()]
        if kind == "outer" and not m["position"]:
            raise RecordingError(f"{name}: an outer-race record names its position "
                                 "(@3, @6 or @12)")
        return dict(rate=1000.0 * int(m["rate"]), end=m["end"].lower(), fault=kind,
                    diameter=int(m["size"]) * 1e-3 * INCH,
                    position=POSITIONS.get(m["position"] or "", ""),
                    load=int(m["load"]), number=int(m["number"]))
    m = _NORMAL_NAME.match(name)
    if m:
        return dict(rate=48000.0, end="drive", fault="none", diameter=0.0, position="",
                    load=int(m["load"]), number=int(m["number"]))
    raise RecordingError(f"{name}: not a CWRU file name (expected e.g. "
                         "12k_Drive_End_IR007_0_105.mat, 48k_Drive_End_OR021@3_0_250.mat or "
                         "normal_0_97.mat)")


def read_cwru(path, channel: str = "DE") -> Recording:
    """One CWRU ``.mat`` file by its published name; ``channel`` DE, FE or BA."""
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    path = Path(path)
    label = parse_cwru_name(path.name)
    channel = channel.upper()
    try:
        data = loadmat(path)
    except FileNotFoundError:
        raise RecordingError(f"{path}: no such file") from None
    except (MatReadError, Exception) as exc:  # noqa: BLE001 - a damaged file fails anywhere
        raise RecordingError(f"{path}: not a readable MAT file ({type(exc).__name__}: "
                             f"{str(exc)[:120]})") from None
    found = {}
    for key in data:
        m = _VARIABLE.match(key)
        if m:
            found.setdefault(int(m["number"]), {})[m["channel"]] = key
    if not found:
        raise RecordingError(f"{path}: no Xnnn_DE_time, _FE_time or _BA_time variable (has "
                             f"{', '.join(k for k in data if not k.startswith('__')) or 'none'})")
    note = ""
    if label["number"] in found:
        number = label["number"]
    elif len(found) == 1:
        number = next(iter(found))
        note = (f"the file holds X{number:03d}_* rather than X{label['number']:03d}_* "
                "(as CWRU's own 174.mat holds X173_*); read as published")
    else:
        raise RecordingError(f"{path}: variables of records {sorted(found)}, none of them "
                             f"{label['number']}: which one is meant is unclear")
    if channel not in found[number]:
        raise RecordingError(f"{path}: no X{number:03d}_{channel}_time (has "
                             f"{', '.join(sorted(found[number].values()))})")
    signal = _check_signal(path, data[found[number][channel]], label["rate"]) * G
    rpm_keys = [k for k in data if re.fullmatch(rf"X0*{number}RPM", k)]
    if rpm_keys:
        rpm = float(np.asarray(data[rpm_keys[0]], dtype=float).reshape(-1)[0])
        if not (math.isfinite(rpm) and 100.0 <= rpm <= 20000.0):
            raise RecordingError(f"{path}: {rpm_keys[0]} = {rpm!r} rpm: not a shaft speed")
    else:
        rpm = NOMINAL_RPM[label["load"]]
        note = "; ".join(filter(None, [note, f"no X{number:03d}RPM: the nominal {rpm:g} rpm "
                                             f"of {label['load']} hp"]))
    end = {"DE": "drive", "FE": "fan", "BA": label["end"]}[channel]
    return Recording(path=str(path), signal=signal, sample_rate=label["rate"],
                     speed=rpm * 2.0 * math.pi / 60.0,
                     bearing=BearingGeometry(**CWRU_BEARINGS[end]), fault=label["fault"],
                     diameter=label["diameter"], position=label["position"],
                     load=float(label["load"]), channel=channel, note=note)


def _read_plain(path: Path) -> tuple[np.ndarray, float | None]:
    """(samples, the file's own sample rate or None) of an NPZ, CSV or WAV file."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as z:
                name = next((k for k in ("signal", "accel") if k in z.files),
                            z.files[0] if len(z.files) == 1 else None)
                if name is None:
                    raise RecordingError(f"{path}: expected an array named signal or accel "
                                         f"(has {', '.join(z.files)})")
                x = z[name]
                rate = float(z["sample_rate"]) if "sample_rate" in z.files else None
            return x, rate
        if suffix == ".csv":
            text = path.read_text().splitlines()
            head = text[0].split(",") if text else []
            try:
                float(head[0])
                rows = text
                col = 0
            except (ValueError, IndexError):
                rows = text[1:]
                names = [h.strip().lower() for h in head]
                col = names.index("channel") if "channel" in names else 0
            return np.array([float(r.split(",")[col]) for r in rows if r.strip()]), None
        if suffix == ".wav":
            from scipy.io import wavfile

            rate, x = wavfile.read(path)
            if x.ndim != 1:
                raise RecordingError(f"{path}: {x.shape[1]} channels; give one")
            if x.dtype.kind in "iu":
                x = x / float(np.iinfo(x.dtype).max)
            return x, float(rate)
    except RecordingError:
        raise
    except FileNotFoundError:
        raise RecordingError(f"{path}: no such file") from None
    except (OSError, ValueError, IndexError, KeyError, EOFError) as exc:
        raise RecordingError(f"{path}: cannot read it ({str(exc)[:120]})") from None
    raise RecordingError(f"{path}: unknown format {suffix!r}: .mat (CWRU), .npz, .csv or .wav")


def read_recording(path, *, sample_rate: float | None = None, speed: float | None = None,
                   bearing: BearingGeometry | dict | None = None, units: str = "m/s^2",
                   fault: str = "", diameter: float = 0.0) -> Recording:
    """A recording of your own machine (or a CWRU ``.mat`` file, which needs nothing else).

    Args:
        path: ``.npz``, ``.csv`` or ``.wav`` (or a CWRU ``.mat``).
        sample_rate: Hz; a WAV or an NPZ with ``sample_rate`` carries its own, which
            must agree.
        speed: shaft speed, rad/s.
        bearing: the bearing's geometry (pitch and ball diameters in m, ball count).
        units: ``m/s^2`` or ``g``.
        fault, diameter: the label, where it is known.
    """
    path = Path(path)
    if path.suffix.lower() == ".mat":
        return read_cwru(path)
    x, own_rate = _read_plain(path)
    if sample_rate is None:
        sample_rate = own_rate
    elif own_rate is not None and abs(own_rate - sample_rate) > 1e-9 * sample_rate:
        raise RecordingError(f"{path}: sample rate {sample_rate:g} Hz given, the file says "
                             f"{own_rate:g} Hz")
    if sample_rate is None:
        raise RecordingError(f"{path}: give the sample rate (Hz)")
    if speed is None or not (math.isfinite(speed) and speed > 0):
        raise RecordingError(f"{path}: speed = {speed!r}: give the shaft speed, > 0 rad/s")
    if bearing is None:
        raise RecordingError(f"{path}: give the bearing's geometry (pitch_diameter, "
                             "ball_diameter in m, ball_count)")
    if isinstance(bearing, dict):
        bearing = BearingGeometry(**bearing)
    if units not in ("m/s^2", "g"):
        raise RecordingError(f"{path}: units = {units!r}: m/s^2 or g")
    signal = _check_signal(path, x, float(sample_rate)) * (G if units == "g" else 1.0)
    return Recording(path=str(path), signal=signal, sample_rate=float(sample_rate),
                     speed=float(speed), bearing=bearing, fault=fault, diameter=diameter)


def read_directory(directory, channel: str = "DE") -> tuple[list[Recording], list[str]]:
    """Every CWRU ``.mat`` record in ``directory``, by name; and one line per file skipped.

    Raises RecordingError if the directory does not exist or holds no readable record.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise RecordingError(f"{directory}: not a directory (point --real at a folder of "
                             "CWRU .mat files, e.g. a download of your own)")
    records, skipped = [], []
    for path in sorted(directory.glob("*.mat")):
        try:
            records.append(read_cwru(path, channel))
        except RecordingError as exc:
            skipped.append(str(exc))
    if not records:
        raise RecordingError(f"{directory}: no readable CWRU record"
                             + (f" ({len(skipped)} skipped: {skipped[0]})" if skipped else ""))
    return records, skipped
