"""Real recordings in: CWRU's files as published, a user's own, and every bad file as one line."""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio

from bearing_sim_ros import cli
from bearing_sim_ros.diagnosis.detector_bench import load_detector
from bearing_sim_ros.diagnosis.real_bench import rates, run_record
from bearing_sim_ros.io.recordings import (CWRU_BEARINGS, G, INCH, BearingGeometry,
                                          RecordingError, parse_cwru_name, read_cwru,
                                          read_directory, read_recording)

CWRU = Path(__file__).resolve().parents[2] / "shared" / "data" / "cwru"
needs_cwru = pytest.mark.skipif(not CWRU.is_dir(), reason="../shared/data/cwru is not here")


def write_mat(path, number=105, seconds=1.0, rate=12000, rpm=1797, channels=("DE",), **extra):
    t = np.arange(int(seconds * rate)) / rate
    data = {f"X{number:03d}_{c}_time": (0.1 * np.sin(2 * np.pi * 160 * t))[:, None]
            for c in channels}
    if rpm is not None:
        data[f"X{number:03d}RPM"] = np.array([[rpm]], dtype=np.uint16)
    data.update(extra)
    sio.savemat(path, data)
    return path


@pytest.mark.parametrize("name,expected", [
    ("12k_Drive_End_IR007_0_105.mat",
     dict(rate=12000.0, end="drive", fault="inner", position="", load=0, number=105)),
    ("48k_Drive_End_OR021@3_0_250.mat",
     dict(rate=48000.0, end="drive", fault="outer", position="orthogonal", load=0, number=250)),
    ("12k_Fan_End_B014_2_287.mat",
     dict(rate=12000.0, end="fan", fault="ball", position="", load=2, number=287)),
    ("12k_Drive_End_OR007@12_1_161.mat",
     dict(rate=12000.0, end="drive", fault="outer", position="opposite", load=1, number=161)),
    ("normal_0_97.mat",
     dict(rate=48000.0, end="drive", fault="none", position="", load=0, number=97)),
])
def test_cwru_names_give_the_label_and_the_sample_rate(name, expected):
    got = parse_cwru_name(name)
    assert {k: got[k] for k in expected} == expected
    size = {"IR007": 0.007, "OR021": 0.021, "B014": 0.014, "OR007": 0.007}
    inches = next((v for k, v in size.items() if k in name), 0.0)
    assert got["diameter"] == pytest.approx(inches * INCH, rel=1e-12)


@pytest.mark.parametrize("name,message", [
    ("IR007_0_105.mat", "not a CWRU file name"),
    ("12k_Drive_End_OR007_0_130.mat", "names its position"),
    ("12k_Drive_End_IR007_5_105.mat", "not a CWRU file name"),
    ("24k_Drive_End_IR007_0_105.mat", "not a CWRU file name"),
])
def test_names_that_follow_no_pattern_are_one_clear_line(name, message):
    with pytest.raises(RecordingError, match=message):
        parse_cwru_name(name)


def test_a_file_reads_in_m_per_s2_with_its_speed_and_the_skf_geometry(tmp_path):
    path = write_mat(tmp_path / "12k_Drive_End_IR007_0_105.mat", rpm=1796)
    rec = read_cwru(path)
    raw = sio.loadmat(path)["X105_DE_time"].ravel()
    assert np.array_equal(rec.signal, raw * G)                   # g -> m/s^2, exactly
    assert rec.sample_rate == 12000.0 and rec.rpm == pytest.approx(1796.0)
    assert rec.speed == pytest.approx(1796.0 * 2 * math.pi / 60)
    assert rec.bearing == BearingGeometry(**CWRU_BEARINGS["drive"])
    assert rec.bearing.ball_count == 9
    assert rec.bearing.pitch_diameter == pytest.approx(39.04e-3, rel=1e-3)
    assert (rec.fault, rec.label, rec.load, rec.note) == ("inner", "inner 0.007 in", 0.0, "")


def test_cwru_quirks_are_read_with_a_note(tmp_path):
    # CWRU's 174.mat holds X173_*; a record with no RPM takes its load's nominal speed.
    rec = read_cwru(write_mat(tmp_path / "12k_Drive_End_IR014_1_174.mat", number=173))
    assert "X173_* rather than X174_*" in rec.note
    rec = read_cwru(write_mat(tmp_path / "normal_2_99.mat", number=99, rate=48000, rpm=None))
    assert rec.rpm == pytest.approx(1750.0) and "nominal 1750 rpm of 2 hp" in rec.note
    assert rec.sample_rate == 48000.0 and rec.fault == "none"
    both = write_mat(tmp_path / "12k_Drive_End_B007_0_118.mat", number=118,
                     channels=("DE", "FE"))
    assert read_cwru(both, "FE").bearing == BearingGeometry(**CWRU_BEARINGS["fan"])


@pytest.mark.parametrize("make,message", [
    (lambda p: p.write_bytes(b"MATLAB 5.0 MAT-file" + b"\0" * 20), "not a readable MAT file"),
    (lambda p: p.write_bytes(write_mat(p).read_bytes()[:300]), "not a readable MAT file"),
    (lambda p: sio.savemat(p, {"signal": np.ones((10, 1))}), "no Xnnn_DE_time"),
    (lambda p: write_mat(p, channels=("FE",)), "no X105_DE_time"),
    (lambda p: sio.savemat(p, {"X100_DE_time": np.ones((20000, 1)),
                               "X101_DE_time": np.ones((20000, 1))}), "none of them 105"),
    (lambda p: write_mat(p, X105_DE_time=np.full((20000, 1), np.nan)), "NaN or infinite"),
    (lambda p: write_mat(p, seconds=0.1), "needs at least 0.5 s"),
    (lambda p: write_mat(p, X105_DE_time=np.zeros((20000, 1))), "every sample is zero"),
    (lambda p: write_mat(p, rpm=0), "not a shaft speed"),
])
def test_a_bad_cwru_file_is_one_clear_line(tmp_path, make, message):
    path = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    make(path)
    with pytest.raises(RecordingError, match=message) as err:
        read_cwru(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_a_recording_of_your_own(tmp_path):
    geometry = {"pitch_diameter": 0.0465, "ball_diameter": 0.0079, "ball_count": 9}
    x = np.random.default_rng(3).normal(size=10000)
    np.savez(tmp_path / "mine.npz", signal=x, sample_rate=20000.0)
    rec = read_recording(tmp_path / "mine.npz", speed=150.0, bearing=geometry)
    assert np.array_equal(rec.signal, x) and rec.sample_rate == 20000.0
    (tmp_path / "mine.csv").write_text("time,channel\n" + "".join(
        f"{i / 20000},{float(v)!r}\n" for i, v in enumerate(x)))
    rec = read_recording(tmp_path / "mine.csv", sample_rate=20000, speed=150.0,
                         bearing=geometry, units="g")
    assert np.array_equal(rec.signal, x * G)
    from scipy.io import wavfile
    wavfile.write(tmp_path / "mine.wav", 20000, (x / 8 * 32767).astype(np.int16))
    rec = read_recording(tmp_path / "mine.wav", speed=150.0, bearing=geometry)
    assert rec.sample_rate == 20000.0 and rec.signal.size == x.size
    for kwargs, message in [({}, "give the shaft speed"),
                            ({"speed": 150.0}, "give the bearing's geometry"),
                            ({"speed": 150.0, "bearing": geometry, "sample_rate": 10000},
                             "the file says 20000 Hz"),
                            ({"speed": float("nan"), "bearing": geometry}, "speed = nan"),
                            ({"speed": 150.0, "bearing": {**geometry, "ball_diameter": 0.05}},
                             "pitch_diameter > ball_diameter")]:
        with pytest.raises(RecordingError, match=message):
            read_recording(tmp_path / "mine.npz", **kwargs)
    with pytest.raises(RecordingError, match="unknown format"):
        (tmp_path / "mine.txt").write_text("1\n")
        read_recording(tmp_path / "mine.txt", sample_rate=1e4, speed=1.0, bearing=geometry)


def test_a_directory_skips_what_it_cannot_read_and_says_why(tmp_path):
    write_mat(tmp_path / "12k_Drive_End_IR007_0_105.mat")
    (tmp_path / "notes.mat").write_bytes(b"x")
    records, skipped = read_directory(tmp_path)
    assert [Path(r.path).name for r in records] == ["12k_Drive_End_IR007_0_105.mat"]
    assert len(skipped) == 1 and "notes.mat: not a CWRU file name" in skipped[0]
    with pytest.raises(RecordingError, match="not a directory"):
        read_directory(tmp_path / "nope")
    (tmp_path / "12k_Drive_End_IR007_0_105.mat").unlink()
    with pytest.raises(RecordingError, match="no readable CWRU record"):
        read_directory(tmp_path)


def test_the_benchmark_pushes_a_record_as_the_rig_streams_its_blocks(tmp_path):
    """Blocks of 1/50 s, the unwrapped shaft angle from the measured speed, a verdict
    every 0.5 s: the same calls a rig case makes."""
    rec = read_cwru(write_mat(tmp_path / "12k_Drive_End_IR007_0_105.mat", seconds=2.0))
    calls = []

    class Spy:
        def __init__(self, ratios, fs):
            calls.append(("init", ratios.bpfi, fs))

        def push(self, t0, samples, angle, speed):
            calls.append(("push", t0, samples.size, angle, speed))

        def evaluate(self):
            return type("V", (), {"kind": "inner"})()

    result = run_record(rec, Spy)
    pushes = [c for c in calls if c[0] == "push"]
    assert calls[0][2] == 12000.0 and calls[0][1] == pytest.approx(5.4152, rel=1e-4)
    assert len(pushes) == 100 and all(c[2] == 240 for c in pushes)
    assert [c[1] for c in pushes] == pytest.approx([k * 0.02 for k in range(100)])
    assert [c[3] for c in pushes] == pytest.approx([rec.speed * k * 0.02 for k in range(100)])
    assert len(result.verdicts) == 4 and result.found


@needs_cwru
def test_the_development_records_read_as_published():
    records, skipped = read_directory(CWRU)
    assert not skipped and len(records) == 25
    labels = [r.label for r in records]
    for kind in ("inner", "outer", "ball"):
        for size in ("0.007", "0.021"):
            assert labels.count(f"{kind} {size} in") == 4
    normal = next(r for r in records if r.fault == "none")
    assert normal.sample_rate == 48000.0 and normal.signal.size == 243938
    assert all(1720 <= r.rpm <= 1797 for r in records)


@needs_cwru
def test_detectors_on_the_development_records(capsys):
    """What the reference detector and the raw-envelope baseline find on real CWRU
    records today (issue 40 measured inner 8/8, outer 8/8, ball 0/8, healthy 1/1 for
    both): the figures the calibration must keep or raise."""
    records, _ = read_directory(CWRU)
    picked = [r for r in records if r.load in (0.0, 3.0) or r.fault == "none"]
    for spec in (None, "bearing_sim_ros.diagnosis.diagnosability.baseline:RawEnvelopeDetector"):
        got = rates([run_record(r, load_detector(spec)) for r in picked])
        assert got["inner"] == 100.0 and got["outer"] == 100.0 and got["none"] == 100.0
    assert cli.main(["benchmark-detector", "--real", str(CWRU), "--real-only"]) == 0
    out = capsys.readouterr().out
    assert "inner  all        100.0 %  8/8" in out and "real records" in out


def test_benchmark_detector_refuses_a_bad_directory_in_one_line(tmp_path, capsys):
    assert cli.main(["benchmark-detector", "--real", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a directory" in err
