"""Models trained on the rig, scored on real machines: ``bearing-sim benchmark-sim2real``.

A design's dataset is made (or reused) on the dataset engine, two reference
pipelines are trained on its ``train`` split, and each is scored on the rig's
held-out runs (other installations: every run of a design that draws
``installation.seed`` per run is its own installation, and the splits never
share one) and on real records, per window and per record (the majority of its
windows' predictions; ties go to the class first in ``CLASSES``).

The pipelines (scikit-learn random forests, seeded, so the figures repeat):

* ``fft``: the field's usual input. Windows of 1024 samples (no overlap), each
  standardised (zero mean, unit variance), then |FFT|/N of its first half.
* ``envelope``: dimensionless envelope features read at the fault orders, on
  windows of 4096 samples (3 Hz resolution at 12 kHz). For the raw window and
  for the window band-passed to 1 kHz … 0.4 × its rate: the squared envelope
  spectrum's line at 1, 2 and 3 × BPFO, BPFI and 2·BSF and at 1 × and BPFI ± 1
  × the shaft frequency, each as log10 of the largest bin within ±2 % of the
  line over the median of the spectrum within ±20 Hz; and the excess
  kurtosis of both (as log(3 + k)). Nothing in them carries a unit, so the
  sensor's gain and the machine's loudness do not enter.

The anchor: the same pipelines trained on the real records of one fault size
and scored on the real records of the other (CWRU fitted a bearing for each
fault and size, so each size is its own set of installations), both ways; the
healthy record is cut in two halves in time, one for each side.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..io.recordings import G, Recording
from ..physics.kinematics import frequency_ratios

__all__ = ["CLASSES", "PIPELINES", "Sample", "fft_features", "envelope_features",
           "windows", "train", "score", "load_rig_runs", "format_table", "format_spread"]

CLASSES = ("none", "inner", "outer", "ball")
FFT_WINDOW = 1024
ENVELOPE_WINDOW = 4096
PIPELINES = ("fft", "envelope")
SEED = 0


@dataclass(frozen=True)
class Sample:
    """One run or record: its signal (m/s²), rate, speed, bearing and class."""

    name: str
    signal: np.ndarray
    sample_rate: float
    speed: float            # rad/s
    ratios: object          # physics.kinematics.Frequencies (orders of f_R)
    label: str              # one of CLASSES
    group: str = ""         # what it may not share with a test sample (installation, size)


def windows(x: np.ndarray, length: int) -> np.ndarray:
    """(N, length) views of ``x``, one after the other, without overlap."""
    n = x.size // length
    return np.asarray(x[:n * length], dtype=float).reshape(n, length)


def fft_features(w: np.ndarray) -> np.ndarray:
    """|FFT|/N of each standardised window, first half (N, L/2)."""
    w = w - w.mean(axis=1, keepdims=True)
    w = w / np.maximum(w.std(axis=1, keepdims=True), 1e-12)
    return (np.abs(np.fft.rfft(w, axis=1))[:, :w.shape[1] // 2] / w.shape[1]).astype(np.float32)


def _ses(w: np.ndarray) -> np.ndarray:
    from scipy import signal

    env = np.abs(signal.hilbert(w, axis=1)) ** 2
    env = env - env.mean(axis=1, keepdims=True)
    return np.abs(np.fft.rfft(env * np.hanning(w.shape[1]), axis=1))


def _line_ratios(spec: np.ndarray, f: np.ndarray, lines) -> list[np.ndarray]:
    out = []
    for fl in lines:
        peak = np.abs(f - fl) <= max(0.02 * fl, f[1])
        ring = (np.abs(f - fl) <= 20.0 + 0.02 * fl) & ~peak
        num = spec[:, peak].max(axis=1)
        den = np.median(spec[:, ring], axis=1) if ring.any() else np.ones(spec.shape[0])
        out.append(np.log10(np.maximum(num, 1e-30) / np.maximum(den, 1e-30)))
    return out


def envelope_features(w: np.ndarray, fs: float, speed: float, ratios) -> np.ndarray:
    """The envelope pipeline's dimensionless features of each window (N, 26)."""
    from scipy import signal, stats

    fr = speed / (2 * math.pi)
    lines = [k * o * fr for o in (ratios.bpfo, ratios.bpfi, 2 * ratios.bsf) for k in (1, 2, 3)]
    lines += [fr, (ratios.bpfi - 1) * fr, (ratios.bpfi + 1) * fr]
    f = np.fft.rfftfreq(w.shape[1], 1.0 / fs)
    sos = signal.butter(4, [1000.0, 0.4 * fs], "bandpass", fs=fs, output="sos")
    band = signal.sosfiltfilt(sos, w, axis=1)
    cols = []
    for x in (w, band):
        cols += _line_ratios(_ses(x), f, lines)
        cols.append(np.log(3.0 + np.maximum(stats.kurtosis(x, axis=1), -2.9)))
    return np.stack(cols, axis=1).astype(np.float32)


def _features(pipeline: str, s: Sample) -> np.ndarray:
    x = at_12k(s)
    fs = min(s.sample_rate, 12000.0)
    if pipeline == "fft":
        return fft_features(windows(x, FFT_WINDOW))
    return envelope_features(windows(x, ENVELOPE_WINDOW), fs, s.speed, s.ratios)


def at_12k(s: Sample) -> np.ndarray:
    """The signal at 12 kHz (CWRU's fault records' rate); a faster one is decimated."""
    from .calibrate import at_rate

    if s.sample_rate > 12000.0:
        return at_rate(s.signal, s.sample_rate, 12000.0)
    return np.asarray(s.signal, dtype=float)


def train(pipeline: str, samples):
    """A random forest on every window of ``samples`` (seeded: it repeats)."""
    from sklearn.ensemble import RandomForestClassifier

    xs, ys = [], []
    for s in samples:
        f = _features(pipeline, s)
        xs.append(f)
        ys += [s.label] * f.shape[0]
    model = RandomForestClassifier(n_estimators=200, min_samples_leaf=2, random_state=SEED,
                                   n_jobs=1)
    model.fit(np.concatenate(xs), np.array(ys))
    return model


@dataclass(frozen=True)
class Scores:
    windows: dict        # class -> (right, total) over windows
    records: dict        # class -> (right, total) over records
    verdicts: tuple      # (name, label, predicted) per record
    truth: tuple = ()    # every window's class ...
    predicted: tuple = ()   # ... and the model's

    def macro_f1(self) -> float | None:
        """Macro-averaged F1 over the windows' classes present in the truth (%)."""
        if not self.truth:
            return None
        from sklearn.metrics import f1_score

        labels = [c for c in CLASSES if c in set(self.truth)]
        return 100.0 * float(f1_score(self.truth, self.predicted, labels=labels,
                                      average="macro", zero_division=0))

    def rate(self, kind: str = "all", per: str = "records") -> float | None:
        right, total = getattr(self, per).get(kind, (0, 0))
        return 100.0 * right / total if total else None


def score(model, pipeline: str, samples) -> Scores:
    win, rec, verdicts = Counter(), Counter(), []
    tot_w, tot_r = Counter(), Counter()
    truth, predicted = [], []
    for s in samples:
        pred = model.predict(_features(pipeline, s))
        truth += [s.label] * pred.size
        predicted += list(pred)
        counts = Counter(pred)
        top = max(CLASSES, key=lambda c: (counts.get(c, 0), -CLASSES.index(c)))
        verdicts.append((s.name, s.label, top))
        for key in (s.label, "all"):
            win[key] += int(np.sum(pred == s.label))
            tot_w[key] += pred.size
            rec[key] += int(top == s.label)
            tot_r[key] += 1
    return Scores({k: (win[k], tot_w[k]) for k in tot_w},
                  {k: (rec[k], tot_r[k]) for k in tot_r}, tuple(verdicts), tuple(truth),
                  tuple(str(p) for p in predicted))


def from_recording(r: Recording, group: str = "") -> Sample:
    b = r.bearing
    return Sample(r.path.rsplit("/", 1)[-1], r.signal, r.sample_rate, r.speed,
                  frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                   b.contact_angle),
                  r.fault if r.fault in CLASSES else "none", group)


def load_rig_runs(dataset_dir, config) -> tuple[list[Sample], list[Sample]]:
    """(train, test) samples of a finished dataset: the drive-end accelerometer (y)."""
    from pathlib import Path

    import pyarrow.parquet as pq
    from scipy.io import loadmat

    out = Path(dataset_dir)
    rows = pq.read_table(out / "manifest.parquet").to_pylist()
    b = config.bearing
    ratios = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count, b.contact_angle)
    split = {"train": [], "test": []}
    for row in rows:
        if row.get("status") != "ok" or row["split"] not in split:
            continue
        path = out / row["file"]
        if path.suffix == ".mat":
            data = loadmat(path)
            x = next(v for k, v in data.items() if k.endswith("_DE_time")).reshape(-1) * G
            speed = float(row["speed_rad_s"])
        else:
            with np.load(path) as data:
                x = np.asarray(data["right/accel"])[:, 1]
                # A run whose speed changes: its mean speed (the features assume one).
                speed = float(np.mean(data["shaft/speed"])) if "shaft/speed" in data.files \
                    else float(row["speed_rad_s"])
        split[row["split"]].append(Sample(row["run_id"], x, float(row["sample_rate_hz"]),
                                          speed, ratios, row["label"],
                                          str(row.get("installation.seed", row["run_id"]))))
    return split["train"], split["test"]


def anchor(records, pipeline: str) -> Scores:
    """Trained on the real records of one size, scored on the other's, both ways."""
    healthy = [r for r in records if r.fault == "none"]
    sizes = sorted({round(r.diameter, 6) for r in records if r.fault != "none"})
    if len(sizes) < 2:
        return Scores({}, {}, ())
    halves = []
    for r in healthy:
        n = r.signal.size // 2
        halves.append((Recording(r.path + "#first half", r.signal[:n], r.sample_rate, r.speed,
                                 r.bearing, "none"),
                       Recording(r.path + "#second half", r.signal[n:], r.sample_rate, r.speed,
                                 r.bearing, "none")))
    total = None
    for i, (a, b) in enumerate(((sizes[0], sizes[1]), (sizes[1], sizes[0]))):
        tr = [from_recording(r) for r in records if r.fault != "none" and round(r.diameter, 6) == a]
        te = [from_recording(r) for r in records if r.fault != "none" and round(r.diameter, 6) == b]
        tr += [from_recording(h[i]) for h in halves]
        te += [from_recording(h[1 - i]) for h in halves]
        s = score(train(pipeline, tr), pipeline, te)
        total = s if total is None else _add(total, s)
    return total


def _add(a: Scores, b: Scores) -> Scores:
    def merge(x, y):
        return {k: (x.get(k, (0, 0))[0] + y.get(k, (0, 0))[0],
                    x.get(k, (0, 0))[1] + y.get(k, (0, 0))[1]) for k in set(x) | set(y)}
    return Scores(merge(a.windows, b.windows), merge(a.records, b.records),
                  a.verdicts + b.verdicts, a.truth + b.truth, a.predicted + b.predicted)


def format_table(results: dict) -> str:
    """``results[pipeline][column] = Scores``: accuracy (%) per class, windows / records."""
    columns = [c for c in ("rig held out", "real", "anchor (real, other size)")
               if any(c in r for r in results.values())]
    lines = [f"{'pipeline':9} {'class':6} " + " ".join(f"{c:>26}" for c in columns),
             f"{'':16}" + " ".join(f"{'windows / records':>26}" for _ in columns)]
    for pipeline, res in results.items():
        for kind in CLASSES + ("all",):
            cells = []
            for c in columns:
                s = res.get(c)
                w = s.rate(kind, "windows") if s else None
                r = s.rate(kind, "records") if s else None
                n = s.records.get(kind, (0, 0))[1] if s else 0
                cells.append(f"{'-':>26}" if w is None else
                             f"{w:6.1f} % / {r:5.1f} % of {n:<4}".rjust(26))
            lines.append(f"{pipeline:9} {kind:6} " + " ".join(cells))
    return "\n".join(lines)


def format_spread(per_seed: dict, anchors: dict | None = None) -> str:
    """Per-record rates over several design seeds: ``per_seed[seed][pipeline][column]`` =
    Scores. Each cell is the mean over the seeds and, in brackets, the lowest and highest
    (%); the anchor does not depend on the rig's seed and is printed once."""
    anchors = anchors or {}
    columns = ("rig held out", "real")
    head = f"{'pipeline':9} {'class':6} " + " ".join(f"{c + ', records':>26}" for c in columns)
    lines = [head + (f" {'anchor':>8}" if anchors else "")]
    pipelines = next(iter(per_seed.values()))
    for pipeline in pipelines:
        for kind in CLASSES + ("all",):
            cells = []
            for c in columns:
                rates = [res[pipeline][c].rate(kind) for res in per_seed.values()]
                rates = [r for r in rates if r is not None]
                cells.append(f"{'-':>26}" if not rates else
                             f"{np.mean(rates):5.1f} % [{min(rates):5.1f} - {max(rates):5.1f}]"
                             .rjust(26))
            line = f"{pipeline:9} {kind:6} " + " ".join(cells)
            if anchors:
                a = anchors[pipeline].rate(kind) if pipeline in anchors else None
                line += f" {'-':>8}" if a is None else f" {a:6.1f} %"
            lines.append(line)
    return "\n".join(lines)
