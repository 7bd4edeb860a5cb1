"""The reference detector's documented thresholds at their boundaries, and every line it
reports measured where theory puts it."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.diagnosis import detector as diagnosis
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.diagnosis.detector import EnvelopeDetector, kurtogram_bands
from bearing_sim_ros.physics.kinematics import frequency_ratios
from bearing_sim_ros.rig.session import Session, concatenate

from conftest import paper_config

ROOT = Path(__file__).resolve().parents[1]
EPS = 1e-6          # dB, or the relative step for kurtosis and RMS


def documented() -> dict[str, float]:
    """The detector parameters' defaults as docs/diagnosis.md's table gives them."""
    text = (ROOT / "docs" / "diagnosis.md").read_text()
    rows = re.findall(r"^\| `(\w+)` \| ([0-9.]+) \|", text, flags=re.M)
    return {name: float(value) for name, value in rows}


def test_the_defaults_are_the_documented_values():
    doc = documented()
    d = EnvelopeDetector(frequency_ratios(0.052, 0.0119, 8, 0.0), 48000.0)
    for name in ("line_threshold", "outer_threshold", "outer_min_sk", "min_band_rms"):
        assert getattr(d, name) == doc[name], name


def _window(path=None, **overrides):
    """(config, 1 s of right/accel y after 0.5 s, shaft angle, speed) of a paper-rig case."""
    cfg = (load_config(path, {"sensor.noise_stddev": 0.05}) if path else
           paper_config(sensor__noise_stddev=0.05, **overrides))
    data = concatenate(Session(cfg).run(1.5))
    keep = slice(int(0.5 * cfg.sampling.rate), None)
    return (cfg, data["right/accel"][keep, 1], data["shaft/angle"][keep],
            data["shaft/speed"][keep])


def _verdict(cfg, x, angle, speed, **kw):
    b = cfg.bearing
    det = EnvelopeDetector.for_bearing(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                       b.contact_angle, cfg.sampling.rate, **kw)
    n = cfg.sampling.block_size
    for k in range(0, x.size, n):
        det.push(k / cfg.sampling.rate, x[k:k + n], angle[k], speed[k])
    return det.evaluate()


@pytest.fixture(scope="module")
def inner():
    return _window(fault__type="inner")


@pytest.fixture(scope="module")
def outer():
    return _window(path=ROOT / "config" / "outer_jis6306.yaml")


def test_line_threshold_decides_exactly_at_the_family_score(inner):
    cfg, x, angle, speed = inner
    first = _verdict(cfg, x, angle, speed)
    assert first.kind == "inner"
    s = first.scores["inner"]
    assert s > documented()["line_threshold"]
    band = first.band            # fixed, so only the threshold moves
    # "Reaches": a score equal to the threshold is a fault; a hair below it is not.
    at = _verdict(cfg, x, angle, speed, band=band, line_threshold=s)
    below = _verdict(cfg, x, angle, speed, band=band, line_threshold=s - EPS)
    over = _verdict(cfg, x, angle, speed, band=band, line_threshold=s + EPS)
    assert at.kind == "inner" and at.scores["inner"] == s
    assert below.kind == "inner"
    assert over.kind != "inner" and over.scores["inner"] == s


def test_outer_threshold_and_the_kurtosis_floor_decide_exactly_at_their_values(outer):
    cfg, x, angle, speed = outer
    first = _verdict(cfg, x, angle, speed)
    assert first.kind == "outer"
    s, sk = first.scores["outer"], first.spectral_kurtosis
    assert s > documented()["outer_threshold"] and sk > documented()["outer_min_sk"]
    band = first.band
    # (The inner family's own threshold out of the way: it ranks by evidence over threshold.)
    only = dict(band=band, line_threshold=1e3)
    assert _verdict(cfg, x, angle, speed, outer_threshold=s, **only).kind == "outer"
    assert _verdict(cfg, x, angle, speed, outer_threshold=s - EPS, **only).kind == "outer"
    assert _verdict(cfg, x, angle, speed, outer_threshold=s + EPS, **only).kind == "none"
    # The floor on the band's spectral kurtosis: at it the verdict stands, just above it
    # the outer lines count as the healthy compliance.
    assert _verdict(cfg, x, angle, speed, outer_min_sk=sk).kind == "outer"
    assert _verdict(cfg, x, angle, speed, outer_min_sk=sk * (1 + EPS)).kind != "outer"


def test_min_band_rms_keeps_a_band_of_exactly_that_level_and_drops_a_quieter_one(inner):
    cfg, x, _, _ = inner
    fs = cfg.sampling.rate
    (top,) = kurtogram_bands(x, fs, min_bandwidth=1000.0, count=1)
    level = float(np.std(signal.sosfilt(diagnosis._sos(top.lo, top.hi, fs), x)))
    assert level > documented()["min_band_rms"]
    kept = kurtogram_bands(x, fs, min_bandwidth=1000.0, min_rms=level, count=1)
    dropped = kurtogram_bands(x, fs, min_bandwidth=1000.0, min_rms=level * (1 + EPS), count=1)
    assert kept == [top]
    assert top not in dropped
    # And with no band loud enough, the verdict says so: nothing a sensor could resolve.
    cfg0, x0, a0, s0 = inner
    quiet = _verdict(cfg0, x0 * 1e-3, a0, s0)
    assert quiet.kind == "none" and "no band above 0.02 m/s^2" in quiet.notes[0]


def theory_orders(r) -> dict[str, float]:
    """Each published line's order of f_R from the kinematics, written out here (not taken
    from the detector): the outer train and its harmonics, the inner one with its shaft-rate
    sidebands, and twice the ball spin with its cage-rate sidebands and the cage itself."""
    return {"bpfo": r.bpfo, "2bpfo": 2 * r.bpfo, "3bpfo": 3 * r.bpfo,
            "bpfi": r.bpfi, "bpfi-fr": r.bpfi - 1.0, "bpfi+fr": r.bpfi + 1.0,
            "2bpfi": 2 * r.bpfi, "two_bsf": 2 * r.bsf, "two_bsf-ftf": 2 * r.bsf - r.ftf,
            "two_bsf+ftf": 2 * r.bsf + r.ftf, "ftf": r.ftf}


@pytest.mark.parametrize("name", sorted(theory_orders(frequency_ratios(0.052, 0.0119, 8, 0.0))))
def test_every_reported_line_is_measured_at_its_theoretical_frequency(name):
    """A carrier amplitude-modulated at one line's frequency: that line, and only a line
    at that frequency, stands out; moved 10 Hz off (outside the line's +-1 Hz and the
    floor's +-3 Hz, where the 1 s Hann window's leakage has fallen away), it no longer does."""
    fs, seconds, omega = 48000.0, 1.0, 2 * math.pi * 150.0   # 1 Hz is under 2 % of FTF
    ratios = frequency_ratios(0.052, 0.0119, 8, 0.0)
    lines = theory_orders(ratios)
    f_line = lines[name] * omega / (2 * math.pi)
    t = np.arange(int(fs * seconds)) / fs
    rng = np.random.default_rng(3)

    def snr_with_line_at(f):
        x = np.sin(2 * math.pi * 5000.0 * t) * (1.0 + 0.5 * np.cos(2 * math.pi * f * t))
        x = x + 0.05 * rng.standard_normal(t.size)
        det = EnvelopeDetector(ratios, fs, band=(3000.0, 7000.0))
        for k in range(0, t.size, 960):
            det.push(t[k], x[k:k + 960], omega * t[k], omega)
        v = det.evaluate()
        assert set(v.snr) == set(lines)           # every line of every family is reported
        return v.snr

    on = snr_with_line_at(f_line)
    assert on[name] > 30.0, (name, f_line, on[name])
    for other, order in lines.items():           # lines elsewhere see only the floor
        if abs(order - lines[name]) * 150.0 > 4.0:
            assert on[other] < 10.0, (name, other, on[other])
    off = snr_with_line_at(f_line + 10.0)
    assert off[name] < 10.0, (name, off[name])     # noise alone: the best of 9 bins, 5-8 dB
