"""The realistic preset reproduces the real CWRU pattern, and tells detectors apart.

Smith & Randall's grades of the 12 kHz drive-end records (``published.yaml``) are
the yardstick: inner-race faults are all clearly diagnosable, ball faults the
hardest, outer-race ones mostly clear. The rig's realistic preset is graded by
the benchmark's three methods and, for Method 1, by a grader written here from
the definition alone (its own analytic signal, window, line search and floor),
so a mistake in the benchmark's code cannot grade its own output.
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.diagnosis import detector_bench
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.diagnosis.diagnosability import benchmark, methods

from conftest import ROOT

pytestmark = pytest.mark.slow

REALISTIC = ROOT / "config" / "cwru_realistic_12k.yaml"
BASELINE = "bearing_sim_ros.diagnosis.diagnosability.baseline:RawEnvelopeDetector"


@pytest.fixture(scope="module")
def base():
    return load_config(REALISTIC)


@pytest.fixture(scope="module")
def grid(base):
    return benchmark.run_grid(base, workers=2)


@pytest.fixture(scope="module")
def signals(base):
    return {case: benchmark.simulate_case(base, case) for case in benchmark.cwru_cases()}


# -- an independent Method 1 grader --------------------------------------------------------

def analytic(x):
    """x + i H(x) by the FFT: the negative frequencies set to 0, the positive doubled."""
    n = x.size
    spec = np.fft.fft(x)
    h = np.zeros(n)
    h[0] = 1.0
    h[1:(n + 1) // 2] = 2.0
    if n % 2 == 0:
        h[n // 2] = 1.0
    return np.fft.ifft(spec * h)


def m1_snr(x, fs, f0):
    """SNR (dB) of the line at f0 in the squared envelope spectrum of the raw signal."""
    env = np.abs(analytic(x - x.mean())) ** 2
    env = env - env.mean()
    n = env.size
    w = 0.5 - 0.5 * np.cos(2 * math.pi * np.arange(n) / (n - 1))
    amp = np.abs(np.fft.rfft(env * w, n=4 * n))
    f = np.arange(amp.size) * fs / (4 * n)
    line = amp[np.abs(f - f0) <= 1.0].max()
    ring = (np.abs(f - f0) <= 25.0) & (np.abs(f - f0) > 3.0)
    return 20 * math.log10(line / np.median(amp[ring]))


def m1_grade(x, fs, family, freqs):
    f0, harmonics, sides = methods.lines(family, freqs)
    fund = m1_snr(x, fs, f0)
    harm = [m1_snr(x, fs, h) for h in harmonics]
    support = max(harm + [m1_snr(x, fs, s) for s in sides])
    if fund >= methods.Y_FUNDAMENTAL and support >= methods.SUPPORT:
        return "Y", fund
    return ("P" if max([fund] + harm) >= methods.P_LINE else "N"), fund


# -- the grader's own numbers ---------------------------------------------------------------

def test_noise_alone_gives_the_line_snr_the_grading_is_built_on():
    rng = np.random.default_rng(2015)
    snr = []
    for _ in range(40):
        spec = methods.squared_envelope_spectrum(rng.standard_normal(24000), 12000.0)
        snr += [methods.analysis.line_snr(spec, f, tol=methods.TOL)
                for f in rng.uniform(100, 1000, 20)]
    median, p95, p999 = np.percentile(snr, [50, 95, 99.9])
    assert 3.7 < median < 4.7 and 7.6 < p95 < 8.6 and p999 < methods.P_LINE + 1.0
    assert methods.P_LINE > p95 + 1.5                   # P is out of noise's reach


def test_a_clear_fault_line_grades_y_and_noise_grades_n():
    fs, n = 12000.0, 24000
    t = np.arange(n) / fs
    rng = np.random.default_rng(1)
    carrier = np.sin(2 * math.pi * 3000 * t)
    impacts = (1 + np.cos(2 * math.pi * 100.0 * t)) ** 4 * carrier
    from bearing_sim_ros.physics.kinematics import Frequencies
    freqs = Frequencies(shaft=30.0, ftf=12.0, bpfo=100.0, bpfi=160.0, bsf=70.0)
    spec = methods.squared_envelope_spectrum(impacts + 0.5 * rng.standard_normal(n), fs)
    assert methods.grade(spec, "outer", freqs).grade == "Y"
    noise = methods.squared_envelope_spectrum(rng.standard_normal(n), fs)
    assert methods.grade(noise, "outer", freqs).grade == "N"


# -- the published pattern ------------------------------------------------------------------

def count(grid, kind):
    return benchmark.counts(grid, kind)


def test_the_published_pattern_holds_on_the_realistic_preset(grid):
    inner, ball, outer = count(grid, "inner"), count(grid, "ball"), count(grid, "outer")
    assert inner["Y"] >= 10                             # real: 12 Y of 12
    assert ball["Y"] <= 6 and ball["N"] >= 2            # real: 3 Y, 4 P, 5 N
    assert outer["Y"] >= 8 and outer["N"] <= 2          # real: 9 Y, 2 P, 1 N
    for r in grid:
        if r.case.kind == "none":
            assert all(r.grades[m][f].grade != "Y" for m in methods.METHODS
                       for f in methods.FAMILIES), r.case
    # Ball is the hardest fault by every method.
    for m in methods.METHODS:
        y = {k: sum(r.grade(m) == "Y" for r in grid if r.case.kind == k) for k in
             ("inner", "ball", "outer")}
        assert y["ball"] < min(y["inner"], y["outer"]), (m, y)


def test_an_independent_method_1_grader_agrees(grid, signals):
    ours = {r.case: r for r in grid}
    agree = 0
    for case, (x, fs, freqs) in signals.items():
        fams = [case.kind] if case.kind != "none" else list(methods.FAMILIES)
        grades = [m1_grade(x, fs, f, freqs)[0] for f in fams]
        mine = min(grades, key="YPN".index)
        agree += mine == ours[case].grade(1)
        if case.kind == "none":
            assert mine != "Y", case
    assert agree >= len(signals) - 2, agree


def test_fault_size_matters_in_the_signal(signals):
    """The 0.021 in race faults are louder than the 0.007 in ones (RMS of the housing
    signal, as in the real inner-race records: 0.47 against 0.30 g). By Method 1 both sizes
    of the calibrated race faults stand at some 30 dB, as real ones do; the calibrated ball
    spall lies off the rolling track (procedure F4: no real ball record shows a struck
    passage), so its sizes both sit at the floor, and the published-pattern test keeps them
    under a Y."""
    for kind in ("inner", "outer"):
        rms = {}
        for size in (benchmark.SIZES[0], benchmark.SIZES[2]):
            rms[size] = np.median([np.std(x) for case, (x, fs, freqs) in signals.items()
                                   if case.kind == kind and case.diameter == size])
        assert rms[benchmark.SIZES[2]] > rms[benchmark.SIZES[0]], (kind, rms)


def test_the_table_prints_beside_the_published_one(grid):
    text = benchmark.format_table(grid, 1.0, cases=True)
    assert "published best (Smith & Randall 2015)" in text
    pub = benchmark.published()["best_grade"]
    assert (pub["inner"]["Y"], pub["ball"]["N"], pub["outer"]["P"]) == (12, 5, 2)
    row = next(line for line in text.splitlines() if line.startswith("ball "))
    c = count(grid, "ball")
    assert f"{c['Y']:>2}/{c['P']:>2}/{c['N']:>2}" in row and " 3/ 4/ 5" in row


# -- detectors told apart -------------------------------------------------------------------

def test_the_reference_detector_does_as_well_as_a_raw_envelope_one_on_the_realistic_grid(base):
    """On the real development records the two score alike (test_sim2real.py holds the rig's
    rates to the real ones); on the rig the reference must not do worse in any type."""
    cases = detector_bench.default_cases(grid="realistic")
    ref = detector_bench.run_benchmark(base, None, cases, workers=2)
    raw = detector_bench.run_benchmark(base, BASELINE, cases, workers=2)
    for kind in ("inner", "outer", "ball", "none"):
        assert detector_bench.accuracy(ref, kind) >= detector_bench.accuracy(raw, kind), kind
    by_kind = {k: detector_bench.accuracy(ref, k) for k in ("inner", "outer", "ball")}
    assert by_kind["ball"] < min(by_kind["inner"], by_kind["outer"])     # ball the hardest
    assert detector_bench.accuracy(ref, "none") == 100.0                 # no false verdict
