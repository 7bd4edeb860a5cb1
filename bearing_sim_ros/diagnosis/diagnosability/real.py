"""The project's own grades of real records, beside the rig's (``--real DIR``).

Each real record is graded by the same three methods and thresholds as a rig
case (:func:`.benchmark.grade_signal`), on a stretch as long as a rig case's
(``SECONDS`` from ``SETTLE`` s into the record: the SNR of a line depends on the
length analysed, so the two columns compare like with like), at the record's
own rate, with the characteristic frequencies of its bearing at its measured
speed.
"""

from __future__ import annotations

from ...io.recordings import Recording
from ...physics.kinematics import characteristic_frequencies
from . import benchmark
from .benchmark import SECONDS, SETTLE, Case, CaseGrade, counts

__all__ = ["grade_records", "format_beside", "same_classes"]


class RealCase(Case):
    """A real record in the place of a rig case (no installation seed: it is a machine)."""

    @property
    def installation(self) -> int:
        return -1


def grade_record(record: Recording) -> CaseGrade:
    fs = record.sample_rate
    start = int(round(SETTLE * fs))
    x = record.signal[start:start + int(round(SECONDS * fs))]
    b = record.bearing
    freqs = characteristic_frequencies(record.speed, b.pitch_diameter, b.ball_diameter,
                                       b.ball_count, b.contact_angle)
    kind = record.fault if record.fault in ("inner", "outer", "ball") else "none"
    return CaseGrade(RealCase(kind, record.diameter if kind != "none" else 0.0, record.speed),
                     benchmark.grade_signal(x, fs, freqs))


def grade_records(records) -> list[CaseGrade]:
    return [grade_record(r) for r in records]


def same_classes(rig, real):
    """The rig's cases of the fault types and sizes that the real records hold."""
    have = {(r.case.kind, round(r.case.diameter, 7)) for r in real}
    return [r for r in rig if (r.case.kind, round(r.case.diameter, 7)) in have]


def format_beside(rig, real, source: str) -> str:
    """Best grades Y/P/N per type: the rig's grid (all of it, and its cases of the real
    records' sizes), the real records, the published counts."""
    pub = benchmark.published()["best_grade"]
    same = same_classes(rig, real)

    def cell(c):
        return f"{c['Y']:>2}/{c['P']:>2}/{c['N']:>2}"

    lines = [f"best grade Y/P/N per fault type: the rig's grid ({len(rig)} cases), the "
             f"real records in {source} ({len(real)}), and Smith & Randall's grades of all "
             "CWRU 12 kHz drive-end records", "",
             f"{'fault':7} {'rig':>10} {'rig, sizes':>11} {'real':>10} {'published':>10}"]
    for kind in ("inner", "ball", "outer", "none"):
        n_real = sum(r.case.kind == kind for r in real)
        lines.append(f"{kind:7} {cell(counts(rig, kind)):>10} {cell(counts(same, kind)):>11} "
                     f"{cell(counts(real, kind)) if n_real else '-':>10} "
                     f"{cell(pub[kind]) if kind in pub else '(never Y)':>10}")
    lines += ["", "rig, sizes: the rig's cases of the fault sizes the real records have, at "
              "the four loads; the Y counts there compare with the real ones case for case."]
    return "\n".join(lines)
