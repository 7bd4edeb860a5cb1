"""``bearing-sim benchmark-diagnosability``: the CWRU grid graded as Smith & Randall graded it.

The grid is CWRU's 12 kHz drive-end one: inner-race, ball and outer-race (6
o'clock) faults of 0.007, 0.014 and 0.021 in at the four loads (1797, 1772,
1750 and 1730 rpm), and the healthy bearing at the same loads. As at CWRU,
each fault and size is one installation (its own ``installation.seed``, from
``INSTALLATIONS``), run at the four loads. Each run is settled for
``SETTLE`` s and analysed over ``SECONDS`` s of the right (drive-end)
accelerometer's y axis, the 12 o'clock sensor.

Each case is graded by the three methods (``methods.py``), and its best grade
is what the table counts, beside the published counts
(``published.yaml``). A healthy run is graded for every family, and counts
its best grade over them: a Y there would be a false diagnosis.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import yaml

from ...rig.config import Config
from ...physics.kinematics import characteristic_frequencies
from ...rig.session import Session, concatenate
from . import methods

__all__ = ["Case", "CaseGrade", "cwru_cases", "grade_case", "run_grid", "format_table",
           "published", "SIZES", "SPEEDS", "INSTALLATIONS", "counts"]

#: m: 0.007, 0.014, 0.021 in
SIZES = (1.778e-4, 3.556e-4, 5.334e-4)
#: rad/s: 1797, 1772, 1750, 1730 rpm (0, 1, 2, 3 hp)
SPEEDS = (188.18, 185.56, 183.26, 181.16)
KINDS = ("inner", "ball", "outer")
#: installation.seed of each (fault, size) and of the healthy bearing: one fitting each.
INSTALLATIONS = {("none", 0.0): 0,
                 **{(kind, size): 1 + 3 * i + j for i, kind in enumerate(KINDS)
                    for j, size in enumerate(SIZES)}}
OUTER_ANGLE = 4.71238898   # rad, 6 o'clock
SETTLE = 0.5               # s
SECONDS = 2.0              # s


@dataclass(frozen=True)
class Case:
    kind: str              # none, inner, ball, outer
    diameter: float        # m (0 for none)
    speed: float           # rad/s

    @property
    def installation(self) -> int:
        return INSTALLATIONS[(self.kind, self.diameter)]

    @property
    def label(self) -> str:
        size = f"{self.diameter / 0.0254:.3f} in" if self.diameter else "-"
        rpm = self.speed * 60 / (2 * np.pi)
        return f"{self.kind:5} {size:9} {rpm:5.0f} rpm"


@dataclass
class CaseGrade:
    case: Case
    #: method -> family -> methods.Grade
    grades: dict = field(default_factory=dict)

    def grade(self, method: int) -> str:
        """The case's grade by ``method``: its own family's, or the best family's if healthy."""
        fams = [self.case.kind] if self.case.kind != "none" else list(methods.FAMILIES)
        return _best([self.grades[method][f].grade for f in fams])

    @property
    def best(self) -> str:
        return _best([self.grade(m) for m in methods.METHODS])


def _best(grades) -> str:
    return min(grades, key="YPN".index)


def cwru_cases() -> list[Case]:
    cases = [Case("none", 0.0, w) for w in SPEEDS]
    cases += [Case(k, d, w) for k, d, w in itertools.product(KINDS, SIZES, SPEEDS)]
    return cases


def case_config(base: Config, case: Case) -> Config:
    """The preset as this case runs it: the fault, the load and the installation."""
    overrides = {"fault.type": case.kind, "fault.bearing": "right", "fault.additional": (),
                 "speed.initial": case.speed, "installation.seed": case.installation}
    if case.kind != "none":
        overrides["fault.diameter"] = case.diameter
    overrides["fault.start_angle"] = OUTER_ANGLE if case.kind == "outer" else 0.0
    return base.with_overrides(overrides)


def simulate_case(base: Config, case: Case) -> tuple[np.ndarray, float, object]:
    """(right accelerometer y after the settling, sample rate Hz, frequencies) of a case."""
    cfg = case_config(base, case)
    session = Session(cfg)
    data = concatenate(session.run(SETTLE + SECONDS))
    fs = cfg.sampling.rate
    x = data["right/accel"][int(round(SETTLE * fs)):, 1]
    b = cfg.bearing
    freqs = characteristic_frequencies(case.speed, b.pitch_diameter, b.ball_diameter,
                                       b.ball_count, b.contact_angle)
    return x, fs, freqs


def grade_signal(x: np.ndarray, fs: float, freqs) -> dict:
    """method -> family -> Grade for one signal."""
    out = {}
    for m in methods.METHODS:
        spec, _ = methods.method_spectrum(m, x, fs, freqs)
        out[m] = {f: methods.grade(spec, f, freqs) for f in methods.FAMILIES}
    return out


def grade_case(base: Config, case: Case) -> CaseGrade:
    x, fs, freqs = simulate_case(base, case)
    return CaseGrade(case, grade_signal(x, fs, freqs))


def _grade_task(case: Case, base_yaml: str) -> CaseGrade:
    from ...rig.config import loads

    return grade_case(loads(base_yaml, source="base"), case)


def run_grid(base: Config, cases=None, *, workers: int | None = 0,
             scheduler: str | None = None) -> list[CaseGrade]:
    """Grade every case, here (``workers=0``) or on the dataset engine's Dask cluster."""
    cases = cwru_cases() if cases is None else list(cases)
    if workers == 0:
        return [grade_case(base, c) for c in cases]
    from ...datasets.engine import cluster

    with cluster(workers, scheduler) as (client, _):
        futures = client.map(_grade_task, cases, base_yaml=base.to_yaml(), pure=False)
        return client.gather(futures)


def published() -> dict:
    """The published best grades (Smith & Randall 2015), with their citation."""
    text = resources.files(__package__).joinpath("published.yaml").read_text()
    return yaml.safe_load(text)


def counts(results, kind: str, method: int | None = None) -> dict:
    """Y, P, N counts of ``kind``'s cases, by one method or by the best of them."""
    out = {"Y": 0, "P": 0, "N": 0}
    for r in results:
        if r.case.kind == kind:
            out[r.best if method is None else r.grade(method)] += 1
    return out


def format_table(results, wall: float, *, cases: bool = False) -> str:
    ref = published()
    head = (f"{'fault':7} {'method 1':>10} {'method 2':>10} {'method 3':>10} "
            f"{'best':>10}   published best (Smith & Randall 2015)")
    lines = [f"{len(results)} runs of {SETTLE:g} + {SECONDS:g} s, right accelerometer y "
             f"({wall:.1f} s wall); grades Y/P/N", "", head]

    def cell(c):
        return f"{c['Y']:>2}/{c['P']:>2}/{c['N']:>2}"

    for kind in ("inner", "ball", "outer", "none"):
        if not any(r.case.kind == kind for r in results):
            continue
        row = [cell(counts(results, kind, m)) for m in methods.METHODS]
        row.append(cell(counts(results, kind)))
        pub = ref["best_grade"].get(kind)
        pub_text = cell(pub) if pub else "(healthy: never Y)"
        lines.append(f"{kind:7} " + " ".join(f"{c:>10}" for c in row) + f"   {pub_text}")
    lines += ["", "Y/P/N = clearly / partly / not diagnosable; healthy rows count the best "
              "grade of any fault family (a Y would be a false diagnosis).",
              f"Published: {ref['citation']}."]
    if cases:
        lines += ["", f"{'case':27} {'inst':>4}  M1 M2 M3  SNR of the fundamental (dB) M1/M2/M3"]
        for r in results:
            fams = [r.case.kind] if r.case.kind != "none" else list(methods.FAMILIES)
            snrs = "/".join(f"{max(r.grades[m][f].fundamental for f in fams):5.1f}"
                            for m in methods.METHODS)
            lines.append(f"{r.case.label:27} {r.case.installation:>4}  "
                         + "  ".join(r.grade(m) for m in methods.METHODS) + f"   {snrs}")
    return "\n".join(lines)


def main(base: Config, out, *, workers=None, scheduler=None, cases=False) -> list[CaseGrade]:
    start = time.perf_counter()
    results = run_grid(base, workers=workers, scheduler=scheduler)
    print(format_table(results, time.perf_counter() - start, cases=cases), file=out)
    return results
