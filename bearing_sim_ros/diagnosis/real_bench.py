"""A detector scored on real records, beside the rig's realistic grid.

``bearing-sim benchmark-detector --real DIR`` pushes each real record through
the same ``push``/``evaluate`` interface as the rig's cases (see
:mod:`.detector_bench`): blocks of 1/50 s, the shaft angle integrated from the
record's measured speed (CWRU has no tachometer), and a verdict every 0.5 s of
signal. A record counts as found when the verdict at its end names its fault,
as a rig case does. The table gives, per fault type and size, the detector's
rate on the real records and on the rig's realistic grid (the same detector, the
same counting), so a rig whose grid ranks detectors unlike the real records
shows at once.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from ..io.recordings import INCH, Recording
from ..physics.kinematics import frequency_ratios

__all__ = ["RealResult", "run_record", "run_records", "format_comparison", "BLOCK_RATE"]

BLOCK_RATE = 50.0       # blocks per second of signal, as the rig streams them
HOP = 0.5               # s of signal between verdicts


@dataclass(frozen=True)
class RealResult:
    path: str
    fault: str
    diameter: float        # m
    load: float | None
    verdict: str
    verdicts: tuple        # every verdict, in order

    @property
    def found(self) -> bool:
        return self.verdict == self.fault


def run_record(record: Recording, factory, *, hop: float = HOP) -> RealResult:
    """The detector built by ``factory(ratios, sample_rate)`` on one real record."""
    b = record.bearing
    det = factory(frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                   b.contact_angle), record.sample_rate)
    fs, x, w = record.sample_rate, record.signal, record.speed
    n = max(1, int(round(fs / BLOCK_RATE)))
    verdicts, last = [], -math.inf
    for start in range(0, x.size - n + 1, n):
        t0 = start / fs
        det.push(t0, x[start:start + n], w * t0, w)     # unwrapped, as the rig's shaft/angle
        t_end = (start + n) / fs
        if t_end - last < hop - 1e-9:
            continue
        v = det.evaluate()
        if v is None:
            continue
        last = t_end
        verdicts.append(v.kind)
    return RealResult(record.path, record.fault, record.diameter, record.load,
                      verdicts[-1] if verdicts else "none", tuple(verdicts))


def run_records(records, factory) -> list[RealResult]:
    return [run_record(r, factory) for r in records]


def _size(d: float) -> str:
    return f"{d / INCH:.3f} in" if d else "-"


def format_comparison(real: list[RealResult], rig=None, detector: str = "") -> str:
    """Per type and size: the rate on the real records, beside the rig's (Result list)."""
    def tally(items):
        out = defaultdict(lambda: [0, 0])
        for kind, size, ok in items:
            out[(kind, size)][0] += ok
            out[(kind, size)][1] += 1
            out[(kind, "all")][0] += ok
            out[(kind, "all")][1] += 1
            out[("all", "all")][0] += ok
            out[("all", "all")][1] += 1
        return out

    real_t = tally((r.fault, _size(r.diameter), r.found) for r in real)
    rig_t = tally((r.case.kind, _size(r.case.diameter), r.verdict == r.case.kind)
                  for r in rig) if rig is not None else {}

    def cell(t, key):
        if key not in t:
            return f"{'-':>14}"
        ok, n = t[key]
        return f"{100.0 * ok / n:6.1f} % {ok:>2}/{n:<2}"

    keys = sorted({k for k in real_t} | set(rig_t),
                  key=lambda k: (k[0] == "all", ("none", "outer", "inner", "ball", "all")
                                 .index(k[0]), k[1] == "all", k[1]))
    head = f"detector {detector or 'reference (EnvelopeDetector)'}: share found, by fault and size"
    lines = [head, "", f"{'fault':6} {'size':9} {'real records':>14} "
             + (f"{'rig realistic grid':>20}" if rig is not None else "")]
    for k in keys:
        lines.append(f"{k[0]:6} {k[1]:9} {cell(real_t, k)}"
                     + (f"   {cell(rig_t, k)}" if rig is not None else ""))
    wrong = [r for r in real if not r.found]
    if wrong:
        lines += ["", "real records missed:"]
        for r in wrong:
            counts = {k: r.verdicts.count(k) for k in dict.fromkeys(r.verdicts)}
            lines.append(f"  {r.path.rsplit('/', 1)[-1]}: {r.fault} -> {r.verdict} "
                         f"(windows: {', '.join(f'{k} {v}' for k, v in counts.items())})")
    return "\n".join(lines)


def rates(results) -> dict[str, float]:
    """Share found (%) per fault type, of real results or rig results."""
    groups = defaultdict(list)
    for r in results:
        kind, ok = ((r.fault, r.found) if isinstance(r, RealResult)
                    else (r.case.kind, r.verdict == r.case.kind))
        groups[kind].append(ok)
        groups["all"].append(ok)
    return {k: 100.0 * float(np.mean(v)) for k, v in groups.items()}
