"""``bearing-sim benchmark-detector``: score a detector against the rig, offline.

Every case is a run of the rig with the fault appearing at ``onset`` seconds
(a scenario event). The detector sees the right bearing's accelerometer block
by block, with the shaft angle and speed, as the node would receive them. The
benchmark counts:

* the confusion matrix of the verdict after the onset (the last verdict of
  the run), true kind against found kind;
* false alarms: faulty verdicts on windows that end before the onset;
* the detection delay: from the onset to the end of the first window whose
  verdict names the right fault.

To score your own algorithm, give ``--detector package.module:Class``. The class
is built as ``Class(ratios, sample_rate)`` (``ratios`` are the characteristic
frequencies over f_R, a ``Frequencies``) and needs two methods:

* ``push(t0, samples, angle, speed)``: one block of samples (1-D, m/s^2) with
  its start time (s) and the shaft angle (rad) and speed (rad/s) there;
* ``evaluate()``: ``None`` before it can judge, else an object with ``.kind``,
  one of none, outer, inner or ball.
"""

from __future__ import annotations

import importlib
import itertools
import statistics
import time
from dataclasses import dataclass

from ..rig.config import Config
from .detector import KINDS, EnvelopeDetector
from ..physics.kinematics import frequency_ratios
from ..rig.frontend import Rig
from ..rig.scenario import loads_scenario

__all__ = ["Case", "run_case", "run_benchmark", "load_detector", "format_report"]


@dataclass(frozen=True)
class Case:
    kind: str            # none, outer, inner, ball
    diameter: float      # m
    speed: float         # rad/s
    noise: float | None  # m/s^2 (None: the base config's)
    installation: int | None = None   # installation.seed (None: the base config's)


@dataclass
class Result:
    case: Case
    verdict: str
    false_alarms: int
    windows_before: int
    delay: float | None  # s, None if never found


def load_detector(spec: str | None):
    """The detector factory: the reference one, or ``module:Class``."""
    if not spec:
        return lambda ratios, fs: EnvelopeDetector(ratios, fs)
    module, _, name = spec.partition(":")
    if not name:
        raise ValueError(f"--detector {spec!r}: expected package.module:Class")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"--detector {spec!r}: {exc}") from None


def run_case(base: Config, case: Case, factory, *, seconds: float, onset: float,
             hop: float = 0.5) -> Result:
    fault = {"type": case.kind, "bearing": "right", "diameter": case.diameter}
    if case.kind == "outer":
        fault["angle"] = 4.71238898
    events = [{"at": 0.0, "speed": case.speed}]
    if case.kind != "none":
        events.append({"at": onset, "fault": fault})
    overrides = {"fault.type": "none", "fault.additional": (), "speed.initial": case.speed}
    if case.noise is not None:
        overrides["sensor.noise_stddev"] = case.noise
    if case.installation is not None:
        overrides["installation.seed"] = case.installation
    cfg = base.with_overrides(overrides)
    import yaml
    rig = Rig(cfg, scenario=loads_scenario(yaml.safe_dump({"events": events})))
    b = cfg.bearing
    det = factory(frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                   b.contact_angle), cfg.sampling.rate)
    last_eval = -1e9
    verdict, false_alarms, before, delay = "none", 0, 0, None
    for _ in range(int(round(seconds * cfg.sampling.block_rate))):
        block, _ = rig.step()
        det.push(block.t0, block["right/accel"][:, 1], float(block["shaft/angle"][0]),
                 float(block["shaft/speed"][0]))
        t_end = block.t0 + block.n / block.sample_rate
        if t_end - last_eval < hop - 1e-9:
            continue
        v = det.evaluate()
        if v is None:
            continue
        last_eval = t_end
        if t_end <= onset or case.kind == "none":
            before += 1
            false_alarms += v.kind != "none"
        if t_end > onset and case.kind != "none" and delay is None and v.kind == case.kind:
            delay = t_end - onset
        verdict = v.kind
    return Result(case, verdict, false_alarms, before, delay)


#: Benchmark grids: defect sizes (m), speeds (rad/s) and sensor noise levels (m/s^2).
GRIDS = {
    # The paper's rig: two sizes, three speeds.
    "paper": ((2e-4, 5e-4), (200.0, 300.0, 400.0), (0.05, 0.3)),
    # CWRU's drive-end sizes (0.007, 0.014, 0.021 in) and speeds (1797 ... 1730 rpm).
    "cwru": ((1.778e-4, 3.556e-4, 5.334e-4), (188.18, 185.56, 183.26, 181.16), (0.05, 0.3)),
}


#: The realistic grid: CWRU's sizes and loads on a realistic preset, its own noise, one
#: installation per fault and size (as ``benchmark-diagnosability`` runs it).
REALISTIC = "realistic"


def realistic_cases(quick: bool = False) -> list[Case]:
    from .diagnosability.benchmark import INSTALLATIONS, SIZES, SPEEDS

    speeds = SPEEDS[:1] if quick else SPEEDS
    cases = [Case("none", 0.0, w, None, INSTALLATIONS[("none", 0.0)]) for w in speeds]
    cases += [Case(k, d, w, None, INSTALLATIONS[(k, d)]) for k, d, w in
              itertools.product(("outer", "inner", "ball"), SIZES, speeds)]
    return cases


def default_cases(quick: bool = False, grid: str = "paper") -> list[Case]:
    if grid == REALISTIC:
        return realistic_cases(quick)
    if grid not in GRIDS:
        raise ValueError(f"--grid {grid!r}: one of {', '.join([*GRIDS, REALISTIC])}")
    sizes, speeds, noises = GRIDS[grid]
    if quick:
        speeds, noises = speeds[1:2], noises[:1]
    cases = [Case("none", 0.0, w, n) for w, n in itertools.product(speeds, noises)]
    cases += [Case(k, d, w, n) for k, d, w, n in
              itertools.product(("outer", "inner", "ball"), sizes, speeds, noises)]
    return cases


def _run_case_task(case: Case, base_yaml: str, detector: str | None, seconds: float,
                   onset: float) -> Result:
    """One case on a Dask worker: plain data in, plain data out."""
    from ..rig.config import loads

    return run_case(loads(base_yaml, source="base"), case, load_detector(detector),
                    seconds=seconds, onset=onset)


def run_benchmark(base: Config, detector: str | None, cases, *, seconds=4.0, onset=1.5,
                  workers: int | None = None, scheduler: str | None = None):
    """Every case, in parallel on the dataset engine's Dask cluster (``workers=0``: here).

    The detector is named, not passed, so each worker builds its own; its module
    must be importable there (a LocalCluster's workers share this process's path).
    """
    load_detector(detector)                         # a bad name fails before any work
    if workers == 0:
        factory = load_detector(detector)
        return [run_case(base, c, factory, seconds=seconds, onset=onset) for c in cases]
    from ..datasets.engine import cluster

    with cluster(workers, scheduler) as (client, _):
        futures = client.map(_run_case_task, cases, base_yaml=base.to_yaml(),
                             detector=detector, seconds=seconds, onset=onset, pure=False)
        return client.gather(futures)


def format_report(results, seconds: float, onset: float, wall: float) -> str:
    kinds = list(KINDS)
    counts = {(t, v): 0 for t in kinds for v in kinds}
    for r in results:
        counts[(r.case.kind, r.verdict)] += 1
    lines = [f"{len(results)} runs of {seconds:g} s, fault from t = {onset:g} s, "
             f"right bearing, y axis ({wall:.1f} s wall)", "",
             "confusion matrix (rows: true fault, columns: verdict at the end of the run)",
             "         " + "".join(f"{k:>8}" for k in kinds)]
    for t in kinds:
        lines.append(f"{t:>8} " + "".join(f"{counts[(t, v)]:>8}" for v in kinds))
    correct = sum(counts[(k, k)] for k in kinds)
    windows = sum(r.windows_before for r in results)
    alarms = sum(r.false_alarms for r in results)
    no_ball = [r for r in results if r.case.kind != "ball"]
    ball = [r for r in results if r.case.kind == "ball"]
    delays = [r.delay for r in results if r.case.kind != "none" and r.delay is not None]
    missed = sum(1 for r in results if r.case.kind != "none" and r.delay is None)
    lines += ["", f"accuracy       {100.0 * correct / len(results):.1f} % ({correct}/{len(results)})"]
    for label, group in (("  without ball", no_ball), ("  ball alone", ball)):
        if group and len(group) < len(results):
            ok = sum(r.verdict == r.case.kind for r in group)
            lines.append(f"{label} {100.0 * ok / len(group):.1f} % ({ok}/{len(group)})")
    lines.append(f"false alarms   {alarms} of {windows} healthy windows")
    if delays:
        lines.append(f"detection delay after onset: median {statistics.median(delays):.2f} s, "
                     f"max {max(delays):.2f} s ({missed} never found)")
    lines += ["", "accuracy by fault and size"]
    for kind in kinds:
        for size in sorted({r.case.diameter for r in results if r.case.kind == kind}):
            group = [r for r in results if r.case.kind == kind and r.case.diameter == size]
            ok = sum(r.verdict == kind for r in group)
            label = f"{size * 1e3:.3f} mm ({size / 0.0254:.3f} in)" if size else "-"
            lines.append(f"  {kind:5} {label:22} {100.0 * ok / len(group):5.1f} % "
                         f"({ok}/{len(group)})")
    wrong = [r for r in results if r.verdict != r.case.kind]
    if wrong:
        lines += ["", "misclassified:"]
        for r in wrong:
            noise = "" if r.case.noise is None else f", noise {r.case.noise:g} m/s^2"
            inst = "" if r.case.installation is None else f", installation {r.case.installation}"
            lines.append(f"  {r.case.kind:5} {r.case.diameter * 1e3:.3f} mm at "
                         f"{r.case.speed:g} rad/s{noise}{inst} -> {r.verdict}")
    return "\n".join(lines)


def accuracy(results, kind: str | None = None) -> float:
    """Share (%) of runs whose final verdict is right, of one fault kind or of all."""
    group = [r for r in results if kind is None or r.case.kind == kind]
    return 100.0 * sum(r.verdict == r.case.kind for r in group) / len(group)


def main_benchmark(base: Config, detector: str | None, seconds: float, onset: float,
                   quick: bool, out, workers: int | None = None,
                   scheduler: str | None = None, grid: str = "paper") -> list[Result]:
    cases = default_cases(quick, grid)
    start = time.perf_counter()
    results = run_benchmark(base, detector, cases, seconds=seconds, onset=onset,
                            workers=workers, scheduler=scheduler)
    if out is not None:
        print(format_report(results, seconds, onset, time.perf_counter() - start), file=out)
    return results
