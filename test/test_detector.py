"""The reference detector: offline logic, the benchmark, and the closed loop with ROS."""

import re
import subprocess
import sys
import time

import numpy as np
import pytest
from scipy import signal, stats

from bearing_sim_ros import cli
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.dsp import analysis
from bearing_sim_ros.diagnosis.detector import EnvelopeDetector, kurtogram
from bearing_sim_ros.rig.frontend import Rig
from bearing_sim_ros.rig.scenario import loads_scenario

from conftest import PAPER, ROOT, paper_config
from timing import bound, slowness

CONFIGS = {"none": "healthy_jis6306", "inner": "paper_jis6306", "outer": "outer_jis6306",
           "ball": "ball_jis6306"}


def verdicts(cfg, seconds, scenario=None):
    rig = Rig(cfg, scenario=loads_scenario(scenario) if scenario else None)
    b = cfg.bearing
    det = EnvelopeDetector.for_bearing(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                       b.contact_angle, cfg.sampling.rate)
    out = []
    for k in range(int(seconds * 50)):
        block, _ = rig.step()
        det.push(block.t0, block["right/accel"][:, 1], block["shaft/angle"][0],
                 block["shaft/speed"][0])
        if k % 25 == 24:
            v = det.evaluate()
            if v is not None:
                out.append(v)
    return out


@pytest.mark.parametrize("kind", list(CONFIGS))
def test_offline_verdicts_on_the_ready_made_configs(kind):
    found = verdicts(load_config(ROOT / "config" / f"{CONFIGS[kind]}.yaml"), 3.0)
    assert len(found) >= 4 and {v.kind for v in found} == {kind}
    if kind != "none":
        # Impulsive in the band the kurtogram chose; a clear margin over the threshold.
        assert found[-1].confidence > 0.5 and found[-1].spectral_kurtosis > 5
        assert found[-1].scores[kind] > 20
    else:
        assert all(v.spectral_kurtosis < 5 for v in found)


def impulse_train(fs, rate_hz, band, noise, rng, tone_hz=9000.0):
    """1 s of impacts at ``rate_hz`` whose energy lies in ``band`` (Hz), in white noise, with
    a strong steady tone elsewhere (which a kurtogram must ignore: it is not impulsive)."""
    x = np.zeros(fs)
    x[(np.arange(0.0, 1.0, 1.0 / rate_hz) * fs).astype(int)] = 1.0
    sos = signal.butter(4, band, btype="bandpass", fs=fs, output="sos")
    y = signal.sosfilt(sos, x)
    y /= y.std()
    t = np.arange(fs) / fs
    return y + noise * rng.standard_normal(fs) + 5 * noise * np.sin(2 * np.pi * tone_hz * t)


@pytest.mark.parametrize("band", [(2000.0, 3500.0), (5000.0, 7000.0), (12000.0, 16000.0)])
@pytest.mark.parametrize("noise", [0.5, 2.0])
def test_kurtogram_finds_the_band_of_an_impulse_train(band, noise):
    fs = 48000
    rng = np.random.default_rng(7)
    x = impulse_train(fs, 107.0, band, noise, rng)
    found = kurtogram(x, fs, min_bandwidth=600.0)
    centre = 0.5 * (found.lo + found.hi)
    overlap = min(found.hi, band[1]) - max(found.lo, band[0])
    assert band[0] <= centre <= band[1] and overlap >= 0.5 * (found.hi - found.lo), found
    assert found.kurtosis > 4
    # Gaussian noise alone: no band is impulsive.
    assert abs(kurtogram(rng.standard_normal(fs), fs, min_bandwidth=600.0).kurtosis) < 0.5
    # Demodulated there, the 107 Hz train stands far above the envelope's floor.
    spec = analysis.envelope_spectrum(x, fs, band=(found.lo, found.hi))
    assert analysis.line_snr(spec, 107.0) > 20


CWRU = ROOT / "config" / "cwru_6205_de_12k.yaml"


@pytest.mark.parametrize("kind,inches", [("outer", 0.007), ("outer", 0.021), ("inner", 0.007),
                                         ("inner", 0.021), ("ball", 0.014), ("none", 0.0)])
def test_verdicts_on_the_cwru_like_preset(kind, inches):
    cfg = load_config(CWRU, {"fault.type": kind, "fault.diameter": max(inches, 0.007) * 0.0254,
                             "sensor.noise_stddev": 0.3})
    found = verdicts(cfg, 2.5)
    assert found and {v.kind for v in found} == {kind}, [(v.kind, v.scores) for v in found]


def test_a_large_outer_fault_with_low_kurtosis_is_found():
    """0.021 in at 6 o'clock: impacts overlap and ring through the mount, the broad-band
    kurtosis stays under 4 (a kurtosis gate of 6 missed it), the lines do not."""
    cfg = load_config(CWRU, {"fault.type": "outer", "fault.diameter": 5.334e-4})
    rig = Rig(cfg)
    blocks = [rig.step()[0] for _ in range(75)]
    x = np.concatenate([b["right/accel"][:, 1] for b in blocks])[-12000:]
    sos = signal.butter(4, [500.0, 5400.0], btype="bandpass", fs=12000, output="sos")
    assert stats.kurtosis(signal.sosfiltfilt(sos, x - x.mean()), fisher=False) < 4
    found = verdicts(cfg, 2.5)
    assert {v.kind for v in found} == {"outer"}
    assert found[-1].scores["outer"] > 30


def test_order_normalisation_keeps_the_verdict_through_a_run_up():
    found = verdicts(paper_config(), 5.0, "events: [{at: 0.5, ramp: {to: 450.0, rate: 150.0}}]")
    ramping = [v for v in found if 0.5 < v.t_end < 2.0]
    assert ramping and all(v.kind == "inner" for v in found)
    assert found[-1].speed == pytest.approx(450.0, rel=1e-3)


def test_a_gap_restarts_the_window():
    det = EnvelopeDetector.for_bearing(0.052, 0.0119, 8, 0.0, 48000)
    x = np.random.default_rng(0).standard_normal(960)
    for k in range(50):
        det.push(k * 0.02, x, 300.0 * k * 0.02, 300.0)
    assert det.ready
    det.push(1.5, x, 450.0, 300.0)                  # 0.5 s missing
    assert not det.ready and det.evaluate() is None


def test_benchmark_prints_a_confusion_matrix_and_delays(capsys):
    assert cli.main(["benchmark-detector", "--config", str(PAPER), "--quick"]) == 0
    out = capsys.readouterr().out
    rows = {m.group(1): list(map(int, m.group(2).split()))
            for m in re.finditer(r"^\s+(none|outer|inner|ball)\s+([\d ]+)$", out, re.M)}
    assert rows == {"none": [1, 0, 0, 0], "outer": [0, 2, 0, 0], "inner": [0, 0, 2, 0],
                    "ball": [0, 0, 0, 2]}
    assert "accuracy       100.0 % (7/7)" in out
    delay = float(re.search(r"detection delay after onset: median ([\d.]+) s", out).group(1))
    assert delay <= 1.0


def test_benchmark_scores_a_user_detector(capsys):
    sys.path.insert(0, str(ROOT / "test"))
    assert cli.main(["benchmark-detector", "--config", str(PAPER), "--quick",
                     "--detector", "always_inner:AlwaysInner"]) == 0
    out = capsys.readouterr().out
    assert "accuracy       28.6 % (2/7)" in out
    assert re.search(r"^\s+none\s+0\s+0\s+1\s+0$", out, re.M)


def test_benchmark_bad_detector_is_a_clear_error(capsys):
    assert cli.main(["benchmark-detector", "--quick", "--detector", "nope"]) == 2
    assert "expected package.module:Class" in capsys.readouterr().err


# -- closed loop: the rig and the detector as separate processes ---------------------------

@pytest.fixture
def listener():
    from diagnostic_msgs.msg import DiagnosticArray

    from bearing_sim_ros.ros.convert import diagnostic_values
    from rig_harness import probe_node

    got = []

    def on(msg):
        for st in msg.status:
            got.append((st.name, diagnostic_values(st)))

    with probe_node("listener") as (node, spin):
        node.create_subscription(DiagnosticArray, "/envelope_detector/diagnosis", on, 50)
        yield node, got, spin


def right(got):
    return [v for name, v in got if name.endswith("right bearing")]


@pytest.mark.ros
@pytest.mark.parametrize("kind", list(CONFIGS))
def test_closed_loop_verdicts(listener, kind):
    from rig_harness import start_node, stop

    node, got, spin = listener
    config = ROOT / "config" / f"{CONFIGS[kind]}.yaml"
    rig = start_node("--params-file", str(config), "-p", "real_time_factor:=2.0")
    det = start_node(executable="envelope_detector")
    try:
        spin(lambda: len([v for v in right(got) if float(v["window_end_s"]) >= 1.5]) >= 2)
    finally:
        codes = [stop(rig), stop(det)]
    assert all(code == 0 for code, _ in codes), codes
    late = [v for v in right(got) if float(v["window_end_s"]) >= 1.5]
    assert {v["verdict"] for v in late} == {kind}
    for _, values in got:
        for key, text in values.items():
            assert plain(text), (key, text)


def plain(text: str) -> bool:
    """A diagnostic value a consumer can parse: a number, or a bare word."""
    try:
        float(text)
        return True
    except ValueError:
        return re.fullmatch(r"[A-Za-z_]+", text) is not None


def test_diagnostic_values_are_plain_text_whatever_their_numpy_type():
    from bearing_sim_ros.io import messages

    values = {"a": np.float64(399.99166666667224), "b": np.int64(3), "c": np.bool_(True),
              "d": np.float32(0.5), "e": 2.5, "f": "inner", "g": float("nan")}
    out = messages.diagnostics("/x", 0.0, [(messages.OK, "n", "m", values)])
    got = {v["key"]: v["value"] for v in out.fields["status"][0]["values"]}
    assert got == {"a": "399.99166666667224", "b": "3", "c": "True", "d": "0.5", "e": "2.5",
                   "f": "inner", "g": "nan"}
    assert all(plain(v) for v in got.values())


@pytest.mark.ros
def test_runtime_fault_detected_within_bounded_delay(listener):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    from rig_harness import start_node, stop

    from diagnostic_msgs.msg import DiagnosticArray

    from bearing_sim_ros.ros.convert import diagnostic_values

    node, got, spin = listener
    onsets = []
    # The rig's own ground truth says when the fault appeared, in simulation time: on a
    # busy machine the parameter set lands later in the stream than the test can tell.
    node.create_subscription(DiagnosticArray, "/bearing_sim/ground_truth", lambda m: onsets.extend(
        float(diagnostic_values(st)["onset_s"]) for st in m.status if " fault " in st.name), 50)
    rig = start_node("--params-file", str(ROOT / "config" / "healthy_jis6306.yaml"))
    det = start_node(executable="envelope_detector")
    try:
        spin(lambda: any(v["verdict"] == "none" for v in right(got)))
        client = AsyncParameterClient(node, "/bearing_sim")
        spin(client.services_are_ready, timeout=bound(20))
        future = client.set_parameters([Parameter("fault.type", value="inner"),
                                         Parameter("fault.start_angle", value=0.0)])
        spin(future.done)
        # Until a window wholly after the onset has been judged.
        spin(lambda: onsets and any(float(v["window_start_s"]) >= onsets[0] - 1e-9
                                    for v in right(got)), timeout=bound(30))
    finally:
        codes = [stop(rig), stop(det)]
    assert all(code == 0 for code, _ in codes), codes
    first = next(v for v in right(got) if v["verdict"] == "inner")
    assert len(set(onsets)) == 1                        # one fault, one onset
    onset = onsets[0]
    # At the latest the first window the detector judged wholly after the onset says so.
    # (A detector on a starved machine drops blocks and restarts its window: its
    # sensor-data QoS keeps the latest. This bound counts the windows it judged.)
    ends = [float(v["window_end_s"]) for v in right(got)]
    after = [v for v in right(got) if float(v["window_start_s"]) >= onset - 1e-9]
    assert after and onset < float(first["window_end_s"]) <= float(after[0]["window_end_s"])
    # And when it judged every hop (0.5 s) from before the onset to the verdict, as a
    # machine that keeps up does: within window + hop of the onset, plus a hop of slack.
    span = [e for e in ends if onset - 0.5 <= e <= float(first["window_end_s"])]
    if len(span) >= 2 and np.allclose(np.diff(span), 0.5, atol=0.05):
        assert float(first["window_end_s"]) - onset <= 2.0


@pytest.mark.ros
def test_detector_works_unchanged_on_a_replayed_bag(listener, tmp_path):
    from rig_harness import BIN, start_node, stop

    node, got, spin = listener
    bag = tmp_path / "bag"
    assert cli.main(["simulate", "--config", str(ROOT / "config" / "outer_jis6306.yaml"),
                     "-d", "4", "-q", "--record", str(bag)]) == 0
    det = start_node(executable="envelope_detector")
    replay = None
    try:
        # The detector is up once it listens for the blocks and can answer; only then does
        # the replay start. bag_replay creates its publishers, then waits --delay s for
        # subscribers to find them.
        spin(lambda: node.count_subscribers("/bearing_sim/right/accel") >= 1
             and node.count_publishers("/envelope_detector/diagnosis") >= 1)
        # The detector takes its blocks as sensor data (best effort, the latest win): one
        # that falls behind drops blocks and restarts its window, as it should live. So
        # the bag plays at half real time, slower still on a slower machine.
        replay = subprocess.Popen([str(BIN / "bag_replay"), str(bag), "--rate",
                                   f"{0.5 / slowness():.3f}", "--delay", f"{bound(3):.1f}"],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        spin(lambda: replay.poll() is not None and len(right(got)) >= 2, timeout=bound(60))
    finally:
        if replay is not None:
            replay.wait(timeout=bound(30))
        code, out = stop(det)
    assert replay.returncode == 0 and code == 0, out
    assert {v["verdict"] for v in right(got)} == {"outer"}


def test_raw_cdr_blocks_decode_like_messages():
    """The detector reads blocks as raw CDR; that must equal decoding the message, and refuse
    bytes that are not a block."""
    import array

    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from bearing_sim_ros.io import blocks, cdr

    x = np.random.default_rng(3).standard_normal((960, 2))
    fields = blocks.encode(2.5, 48000.0, 41, 3, x)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d["label"], size=d["size"], stride=d["stride"])
                      for d in fields["layout"]["dim"]]
    msg.layout.data_offset = fields["layout"]["data_offset"]
    msg.data = array.array("d", np.asarray(fields["data"]).tobytes())
    for raw in (serialize_message(msg), cdr.encode("std_msgs/msg/Float64MultiArray", fields)):
        got = blocks.decode_cdr(raw)
        want = blocks.decode(msg)
        assert (got.t0, got.sample_rate, got.seq, got.dropped) == (2.5, 48000.0, 41, 3)
        assert np.array_equal(got.samples, want.samples) and np.array_equal(got.samples, x)
    raw = cdr.encode("std_msgs/msg/Float64MultiArray", fields)
    for bad in (b"", raw[:40], b"\x00\x00" + raw[2:], raw[:-8]):
        with pytest.raises(blocks.BlockFormatError):
            blocks.decode_cdr(bad)
