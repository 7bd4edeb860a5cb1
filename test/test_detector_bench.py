"""benchmark-detector's bookkeeping, exactly: which windows count, the delay, the report's
figures and the grids (detector_bench.py). Stub detectors make every verdict known."""

import io
import math
import re
import sys

import pytest

from bearing_sim_ros.diagnosis import detector_bench as bench
from bearing_sim_ros.diagnosis.detector_bench import Case, Result

from conftest import PAPER, ROOT, load_config


class Verdict:
    def __init__(self, kind):
        self.kind = kind


class Recording:
    """Says ``kind`` from the first block on, and notes what it was given."""

    def __init__(self, kind):
        self.kind, self.pushes = kind, []

    def __call__(self, ratios, fs):
        self.ratios, self.fs = ratios, fs
        return self

    def push(self, t0, samples, angle, speed):
        self.pushes.append((t0, len(samples), angle, speed))

    def evaluate(self):
        return Verdict(self.kind)


def test_windows_before_the_onset_are_false_alarm_chances_and_the_delay_is_the_first_right_one():
    """Blocks of 20 ms, a verdict every 0.5 s from the first block on: windows ending at
    0.02, 0.52, 1.02 and 1.52 s. The first three end before a 1.5 s onset; the fourth,
    the first after it, names the fault 0.02 s after the onset."""
    base = load_config(PAPER)
    det = Recording("inner")
    r = bench.run_case(base, Case("inner", 3e-4, 300.0, None), det, seconds=2.0, onset=1.5)
    assert (r.verdict, r.false_alarms, r.windows_before) == ("inner", 3, 3)
    assert r.delay == pytest.approx(0.02, abs=1e-9)
    # The detector got every block: its start time, the samples, and the shaft's angle
    # and speed at the block's first sample.
    n = round(base.sampling.rate / base.sampling.block_rate)
    assert [p[0] for p in det.pushes] == pytest.approx([k * n / base.sampling.rate
                                                        for k in range(100)])
    assert all(p[1] == n for p in det.pushes)
    assert det.pushes[0][2] == 0.0 and det.pushes[0][3] == pytest.approx(300.0)
    step = det.pushes[1][2] - det.pushes[0][2]
    assert step == pytest.approx(300.0 * n / base.sampling.rate, rel=1e-9)
    assert det.fs == base.sampling.rate
    # A healthy run: every window counts as a chance of a false alarm.
    healthy = bench.run_case(base, Case("none", 0.0, 300.0, None), Recording("outer"),
                             seconds=2.0, onset=1.5)
    assert (healthy.verdict, healthy.false_alarms, healthy.windows_before) == ("outer", 4, 4)
    assert healthy.delay is None
    # The wrong fault is never found, so no delay.
    wrong = bench.run_case(base, Case("outer", 3e-4, 300.0, None), Recording("inner"),
                           seconds=2.0, onset=1.5)
    assert wrong.delay is None and wrong.false_alarms == 3


def results():
    def r(kind, d, verdict, alarms=0, before=2, delay=None, noise=0.05, inst=None):
        return Result(Case(kind, d, 188.18, noise, inst), verdict, alarms, before, delay)
    return [r("none", 0.0, "none"), r("none", 0.0, "outer", alarms=1),
            r("outer", 1.778e-4, "outer", delay=0.5), r("outer", 1.778e-4, "inner"),
            r("inner", 3.556e-4, "inner", delay=1.0, inst=7),
            r("ball", 3.556e-4, "none", noise=None, inst=3)]


def test_the_report_gives_each_figure_from_the_results():
    text = bench.format_report(results(), 4.0, 1.5, 12.34)
    assert text.splitlines()[0] == ("6 runs of 4 s, fault from t = 1.5 s, right bearing, y axis "
                                    "(12.3 s wall)")
    rows = {m.group(1): list(map(int, m.group(2).split()))
            for m in re.finditer(r"^\s+(none|outer|inner|ball)\s+([\d ]+)$", text, re.M)}
    assert rows == {"none": [1, 1, 0, 0], "outer": [0, 1, 1, 0], "inner": [0, 0, 1, 0],
                    "ball": [1, 0, 0, 0]}
    assert "accuracy       50.0 % (3/6)" in text
    assert "  without ball 60.0 % (3/5)" in text and "  ball alone 0.0 % (0/1)" in text
    assert "false alarms   1 of 12 healthy windows" in text
    assert "detection delay after onset: median 0.75 s, max 1.00 s (2 never found)" in text
    by_size = text.split("accuracy by fault and size\n")[1].split("\n\n")[0].splitlines()
    assert by_size == ["  none  -                       50.0 % (1/2)",
                       "  outer 0.178 mm (0.007 in)     50.0 % (1/2)",
                       "  inner 0.356 mm (0.014 in)    100.0 % (1/1)",
                       "  ball  0.356 mm (0.014 in)      0.0 % (0/1)"]
    assert text.split("misclassified:\n")[1].splitlines() == [
        "  none  0.000 mm at 188.18 rad/s, noise 0.05 m/s^2 -> outer",
        "  outer 0.178 mm at 188.18 rad/s, noise 0.05 m/s^2 -> inner",
        "  ball  0.356 mm at 188.18 rad/s, installation 3 -> none"]
    # Only one kind: no split into with and without ball.
    only = bench.format_report(results()[:2], 4.0, 1.5, 1.0)
    assert "without ball" not in only and "ball alone" not in only


def test_accuracy_of_all_runs_and_of_one_kind():
    assert bench.accuracy(results()) == pytest.approx(50.0)
    assert bench.accuracy(results(), "outer") == pytest.approx(50.0)
    assert bench.accuracy(results(), "inner") == pytest.approx(100.0)
    assert bench.accuracy(results(), "ball") == 0.0


def test_the_grids_hold_the_documented_sizes_speeds_and_noises():
    cases = bench.default_cases(grid="cwru")
    inches = sorted({round(c.diameter / 0.0254, 6) for c in cases if c.kind != "none"})
    assert inches == [0.007, 0.014, 0.021]                          # CWRU's drive-end sizes
    rpm = sorted({round(c.speed * 60 / (2 * math.pi)) for c in cases}, reverse=True)
    assert rpm == [1797, 1772, 1750, 1730]
    assert sorted({c.noise for c in cases}) == [0.05, 0.3]
    assert len(cases) == 4 * 2 + 3 * 3 * 4 * 2
    assert all(c.diameter == 0.0 for c in cases if c.kind == "none")
    quick = bench.default_cases(quick=True, grid="paper")
    assert {c.speed for c in quick} == {300.0} and {c.noise for c in quick} == {0.05}
    assert len(quick) == 1 + 3 * 2
    realistic = bench.default_cases(quick=True, grid="realistic")
    assert all(c.noise is None and c.installation is not None for c in realistic)
    assert [c.diameter for c in realistic if c.kind == "none"] == [0.0]
    with pytest.raises(ValueError, match="--grid 'nope': one of paper, cwru, realistic"):
        bench.default_cases(grid="nope")


def test_the_benchmark_runs_here_with_no_workers_and_reports_its_wall_time():
    sys.path.insert(0, str(ROOT / "test"))
    out = io.StringIO()
    got = bench.main_benchmark(load_config(PAPER), "always_inner:AlwaysInner", 0.6, 0.3,
                               True, out, workers=0)
    assert [r.case for r in got] == bench.default_cases(True, "paper")
    assert [r.verdict for r in got] == ["inner"] * len(got)
    wall = float(re.search(r"\(([\d.]+) s wall\)", out.getvalue()).group(1))
    assert 0.0 < wall < 600.0


def test_a_case_is_plain_frozen_data():
    case = Case("inner", 3e-4, 300.0, 0.05)
    with pytest.raises(AttributeError):
        case.kind = "outer"
    assert hash(case) == hash(Case("inner", 3e-4, 300.0, 0.05))


def test_a_detector_that_does_not_import_or_lacks_its_class_is_a_clear_error():
    with pytest.raises(ValueError, match=r"--detector 'no_such_module_x:Det': No module named"):
        bench.load_detector("no_such_module_x:Det")
    with pytest.raises(ValueError, match=r"--detector 'math:NoSuchDetector': .*NoSuchDetector"):
        bench.load_detector("math:NoSuchDetector")
    with pytest.raises(ValueError, match="expected package.module:Class"):
        bench.load_detector("math")


def test_run_options_are_keywords_only():
    base = load_config(PAPER)
    with pytest.raises(TypeError):
        bench.run_case(base, Case("none", 0.0, 300.0, None), Recording("none"), 2.0, 1.5)
    with pytest.raises(TypeError):
        bench.run_benchmark(base, None, [], 4.0)


def test_a_case_becomes_a_speed_from_the_start_and_its_fault_at_the_onset(monkeypatch):
    """The scenario a case runs: its speed from t = 0, then at the onset its fault on the
    right bearing; an outer one at 6 o'clock (3 pi / 2, the middle of the load zone)."""
    import yaml

    seen = []
    real = bench.loads_scenario
    monkeypatch.setattr(bench, "loads_scenario",
                        lambda text, *a: seen.append(yaml.safe_load(text)) or real(text, *a))
    base = load_config(PAPER)
    for kind in ("outer", "inner", "none"):
        bench.run_case(base, Case(kind, 3e-4, 250.0, None), Recording("none"), seconds=0.1,
                       onset=0.05)
    outer, inner, healthy = (s["events"] for s in seen)
    assert outer[0] == {"at": 0.0, "speed": 250.0} == inner[0] == healthy[0]
    assert outer[1]["at"] == inner[1]["at"] == 0.05 and len(healthy) == 1
    assert outer[1]["fault"]["angle"] == pytest.approx(3 * math.pi / 2, abs=1e-8)
    assert {k: outer[1]["fault"][k] for k in ("type", "bearing", "diameter")} == {
        "type": "outer", "bearing": "right", "diameter": 3e-4}
    assert "angle" not in inner[1]["fault"]


def test_a_window_that_ends_at_the_onset_is_still_a_false_alarm_chance():
    """Windows end at 0.02, 0.52, 1.02 and 1.52 s. With the onset exactly at the third
    window's end, that window counts as healthy (three chances), and the fault is found
    at the next one, 0.5 s after the onset, not 0 s."""
    base = load_config(PAPER)
    n = round(base.sampling.rate / base.sampling.block_rate)
    onset = 50 * n / base.sampling.rate + n / base.sampling.rate     # as run_case sums it
    r = bench.run_case(base, Case("inner", 3e-4, 300.0, None), Recording("inner"),
                       seconds=2.0, onset=onset)
    assert (r.false_alarms, r.windows_before) == (3, 3)
    assert r.delay == pytest.approx(0.5, abs=1e-9)


def test_the_paper_and_realistic_grids_in_full():
    cases = bench.default_cases(grid="paper")
    assert sorted({c.diameter for c in cases if c.kind != "none"}) == [2e-4, 5e-4]
    assert sorted({c.speed for c in cases}) == [200.0, 300.0, 400.0]
    assert sorted({c.noise for c in cases}) == [0.05, 0.3]
    assert bench.default_cases() == cases
    from bearing_sim_ros.diagnosis.diagnosability.benchmark import SIZES, SPEEDS

    full = bench.realistic_cases()
    assert len(full) == len(SPEEDS) * (1 + 3 * len(SIZES)) > len(bench.realistic_cases(True))


def test_the_benchmark_defaults_to_4_s_runs_with_the_fault_from_1_5_s():
    sys.path.insert(0, str(ROOT / "test"))
    r, healthy = bench.run_benchmark(load_config(PAPER), "always_inner:AlwaysInner",
                                     [Case("inner", 3e-4, 300.0, None),
                                      Case("none", 0.0, 300.0, None)], workers=0)
    assert healthy.windows_before == 8          # every window of a healthy run counts
    # It speaks from its tenth block on, so windows end every 0.5 s from 0.2 s: 0.2, 0.7
    # and 1.2 s before 1.5 s, then 1.7 ... 3.7 s, within the 4 s run (its last block
    # ends at 4.0 s).
    assert (r.windows_before, r.false_alarms, r.verdict) == (3, 3, "inner")
    assert r.delay == pytest.approx(0.2, abs=1e-9)


def test_no_workers_runs_here_and_workers_run_on_the_engines_cluster(monkeypatch):
    """workers=0: every case in this process, no cluster; otherwise each case is a task
    on the dataset engine's cluster, with the base config as text and the detector by
    name (stood in for here by a client that runs the tasks in this process)."""
    import contextlib
    from bearing_sim_ros.datasets import engine

    sys.path.insert(0, str(ROOT / "test"))
    calls = []

    class Client:
        def map(self, fn, cases, **kw):
            calls.append(kw)
            kw = {k: v for k, v in kw.items() if k != "pure"}     # Dask's, not the task's
            return [fn(c, **kw) for c in cases]

        def gather(self, futures):
            return futures

    @contextlib.contextmanager
    def fake(workers, scheduler):
        calls.append((workers, scheduler))
        yield Client(), 1

    monkeypatch.setattr(engine, "cluster", fake)
    base, cases = load_config(PAPER), [Case("none", 0.0, 300.0, None)]
    here = bench.run_benchmark(base, "always_inner:AlwaysInner", cases, seconds=0.6,
                               onset=0.3, workers=0)
    assert calls == []
    there = bench.run_benchmark(base, "always_inner:AlwaysInner", cases, seconds=0.6,
                                onset=0.3, workers=1, scheduler="tcp://127.0.0.1:1")
    assert calls[0] == (1, "tcp://127.0.0.1:1")
    assert calls[1]["detector"] == "always_inner:AlwaysInner"
    assert calls[1]["base_yaml"] == base.to_yaml()
    assert [(r.verdict, r.windows_before) for r in here] == [("inner", 1)] == \
        [(r.verdict, r.windows_before) for r in there]


def test_the_report_counts_the_faults_never_found_and_writes_sizes_in_mm():
    def r(kind, d, delay):
        return Result(Case(kind, d, 188.18, 0.05), kind if delay else "none", 0, 2, delay)
    results = [r("none", 0.0, None), r("none", 0.0, None),
               r("outer", 5.334e-4, 0.5), r("inner", 5.334e-4, None),
               r("ball", 5.334e-4, None), r("ball", 5.334e-4, None)]
    text = bench.format_report(results, 4.0, 1.5, 1.0)
    # Of the four faults one was found (and the two healthy runs are not "missed").
    assert "(3 never found)" in text
    assert "  outer 0.533 mm (0.021 in)    100.0 % (1/1)" in text
    assert "  inner 0.533 mm at 188.18 rad/s, noise 0.05 m/s^2 -> none" in text
