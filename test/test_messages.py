"""The rig's messages as a subscriber sees them: topics, order, stamps, Imu, ground truth.

No ROS: ``MessageStream`` turns a session's blocks into the field dicts the
node publishes and the recorder writes (docs/topics.md).
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.io import blocks, messages as m
from bearing_sim_ros.physics.kinematics import characteristic_frequencies
from bearing_sim_ros.rig.session import Session

from conftest import paper_config

FULL_RATE = [f"{b}/{k}" for b in ("left", "right") for k in ("accel", "velocity",
                                                                 "displacement")]


def values(status):
    return {kv["key"]: kv["value"] for kv in status["values"]}


@pytest.mark.parametrize("t,sec,ns", [(0.0, 0, 0), (1.5, 1, 500_000_000),
                                      (2.9999999999, 3, 0), (12.000000001, 12, 1),
                                      (0.02, 0, 20_000_000),
                                      (1000.9999995, 1000, 999_999_500)])
def test_stamps_round_to_the_nanosecond(t, sec, ns):
    assert m.stamp(t) == {"sec": sec, "nanosec": ns}


def test_every_block_gives_the_topics_in_order_with_its_preamble():
    cfg = paper_config(imu_rate=1000.0, publish_clock=True)
    session = Session(cfg)
    stream = m.MessageStream(cfg, "/rig")
    for k in range(3):
        block = session.advance()
        out = stream.block_messages(block, session.ground_truth(), dropped=k)
        t_end = block.t0 + block.n / block.sample_rate
        topics = [x.topic for x in out]
        n_imu = block.n // 48                      # 48 kHz / 1 kHz
        expected = (["/clock"] + FULL_RATE + ["left/imu"] * n_imu + ["right/imu"] * n_imu
                    + ["shaft/joint_state"] + (["ground_truth"] if k == 0 else []))
        assert topics == expected
        assert all(x.time == t_end for x in out)      # log time: the block's end
        assert out[0].fields == {"clock": m.stamp(t_end)} and out[0].type == m.CLOCK
        for x in out[1:7]:
            d = blocks.decode(x.fields)
            assert (d.t0, d.sample_rate, d.seq, d.dropped) == (block.t0, 48000.0, k, k)
            assert np.array_equal(d.samples, block.channels[x.topic])
            assert x.type == m.FLOAT64_MULTI_ARRAY == m.TOPICS[x.topic]
        js = out[-2 if k == 0 else -1]
        assert js.fields["header"]["stamp"] == m.stamp(block.t0)
        assert js.fields["name"] == ["shaft"] and js.fields["effort"] == []
        assert js.fields["position"] == [float(block.channels["shaft/angle"][0])]
        assert js.fields["velocity"] == [float(block.channels["shaft/speed"][0])]



def test_the_joint_state_gives_the_speed_at_the_block_start_while_ramping():
    cfg = paper_config()
    session = Session(cfg)
    stream = m.MessageStream(cfg)
    session.set_speed(session.speed + 30.0)
    block = session.advance()
    speed = block.channels["shaft/speed"]
    assert speed[1] > speed[0]
    (js,) = [x for x in stream.block_messages(block, session.ground_truth())
             if x.topic == "shaft/joint_state"]
    assert js.fields["velocity"] == [float(speed[0])]


def test_no_clock_and_no_imu_unless_asked():
    cfg = paper_config(imu_rate=0.0, publish_clock=False)
    session = Session(cfg)
    out = m.MessageStream(cfg).block_messages(session.advance(), session.ground_truth())
    assert [x.topic for x in out] == FULL_RATE + ["shaft/joint_state", "ground_truth"]
    # Called without a count, no block was lost.
    assert all(blocks.decode(x.fields).dropped == 0 for x in out[:6])


def test_imu_samples_sit_on_the_global_grid_with_gravity_and_their_covariance():
    noise, drift = 0.2, 0.05
    cfg = paper_config(imu_rate=1000.0, sensor__noise_stddev=noise,
                       sensor__dynamic_bias_stddev=drift)
    session = Session(cfg)
    stream = m.MessageStream(cfg, "/rig")
    stamps = []
    for _ in range(5):
        block = session.advance(700)          # blocks that are not multiples of 48 samples
        imus = [x for x in stream.block_messages(block, session.ground_truth())
                if x.topic == "right/imu"]
        for x in imus:
            h = x.fields["header"]
            stamps.append(h["stamp"]["sec"] + h["stamp"]["nanosec"] * 1e-9)
            assert h["frame_id"] == "right_bearing"
            la = x.fields["linear_acceleration"]
            assert la["z"] == 0.0
            assert x.fields["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
            # REP 145: -1 in the first element marks a quantity not measured; rest 0.
            assert x.fields["orientation_covariance"] == [-1.0] + [0.0] * 8
            assert x.fields["angular_velocity_covariance"] == [-1.0] + [0.0] * 8
            assert x.fields["angular_velocity"] == {"x": 0.0, "y": 0.0, "z": 0.0}
            cov = x.fields["linear_acceleration_covariance"]
            dec = m.Decimator(48000, 1000.0, 2)
            var = noise ** 2 * dec.noise_gain + drift ** 2
            assert cov == pytest.approx([var, 0, 0, 0, var, 0, 0, 0, 0], rel=1e-12)
    # One Imu every 1 ms of simulation time from t = 0, across the block edges.
    assert np.allclose(stamps, np.arange(len(stamps)) * 1e-3, atol=1e-9)
    assert len(stamps) == 3500 // 48 + 1


def test_imu_reads_the_filtered_accelerometer_plus_gravity():
    """Each bearing's Imu is its own accelerometer through the filter, x and y, bit for bit
    (the two bearings share one filter call, each channel filtered on its own)."""
    cfg = paper_config(imu_rate=1000.0)
    session = Session(cfg)
    stream = m.MessageStream(cfg)
    refs = {b: m.Decimator(48000, 1000.0, 2) for b in ("left", "right")}
    for _ in range(4):
        block = session.advance()
        messages = stream.block_messages(block, session.ground_truth())
        for bearing, ref in refs.items():
            idx, expect = ref.process(block.start, block.channels[f"{bearing}/accel"])
            imus = [x for x in messages if x.topic == f"{bearing}/imu"]
            got = np.array([[x.fields["linear_acceleration"]["x"],
                             x.fields["linear_acceleration"]["y"]] for x in imus])
            assert got.shape == expect.shape
            assert np.array_equal(got[:, 0], expect[:, 0]), bearing
            assert np.array_equal(got[:, 1], expect[:, 1] + cfg.rotor.gravity), bearing


def test_the_decimator_does_not_care_how_the_stream_is_cut():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(9000, 2))
    whole = m.Decimator(48000, 2000.0, 2).process(0, x)
    dec = m.Decimator(48000, 2000.0, 2)
    cuts = [0, 7, 500, 2401, 6000, 9000]
    parts = [dec.process(a, x[a:b]) for a, b in zip(cuts, cuts[1:])]
    assert np.array_equal(np.concatenate([p[0] for p in parts]), whole[0])
    assert np.allclose(np.concatenate([p[1] for p in parts]), whole[1], rtol=0, atol=1e-13)
    assert np.array_equal(whole[0], np.arange(0, 9000, 24))


def test_an_imu_rate_that_does_not_divide_the_rate_is_refused():
    with pytest.raises(ValueError, match="imu_rate = 700.0: must divide sampling.rate = "
                                         "48000 Hz"):
        m.Decimator(48000, 700.0, 2)
    with pytest.raises(ValueError, match="imu_rate"):
        m.Decimator(48000, 96000.0, 2)
    assert m.Decimator(48000, 48000.0, 1).factor == 1


def test_ground_truth_cadence_steady_ramping_and_on_change():
    cfg = paper_config()
    session = Session(cfg)
    stream = m.MessageStream(cfg)

    def gt_times(seconds):
        times = []
        for _ in range(int(round(seconds * 50))):
            block = session.advance()
            truth = session.ground_truth()
            if any(x.topic == "ground_truth" for x in stream.block_messages(block, truth)):
                times.append(round(truth.time, 6))
        return times

    steady = gt_times(2.5)
    assert np.allclose(np.diff(steady), m.GT_PERIOD) and len(steady) == 3
    session.set_speed(session.speed + 60.0)        # a new set-point goes out at once
    ramp = gt_times(0.5)                           # the ramp lasts 0.6 s at 100 rad/s^2
    assert ramp == pytest.approx([2.52, 2.62, 2.72, 2.82, 2.92])
    after = gt_times(1.5)                          # steady from 3.12 s: 1 s after the last
    assert after == pytest.approx([3.02, 4.02])


def test_ground_truth_names_the_fault_and_its_line():
    cfg = paper_config()
    session = Session(cfg)
    session.advance()
    truth = session.ground_truth()
    msg = m.MessageStream(cfg, "/rig").ground_truth_message(truth)
    assert msg.topic == "ground_truth" and msg.type == m.DIAGNOSTIC_ARRAY
    main, fault = msg.fields["status"]
    assert main["level"] == m.WARN and main["name"] == "/rig: ground truth"
    assert main["hardware_id"] == "/rig"
    v = values(main)
    d = truth.faults[0].defect
    b = cfg.bearing
    f = characteristic_frequencies(truth.speed, b.pitch_diameter, b.ball_diameter,
                                   b.ball_count, b.contact_angle)
    assert float(v["bpfi_hz"]) == pytest.approx(f.bpfi, rel=1e-12)
    assert float(v["bpfo_hz"]) == pytest.approx(f.bpfo, rel=1e-12)
    assert float(v["two_bsf_hz"]) == pytest.approx(2 * f.bsf, rel=1e-12)
    assert float(v["ftf_hz"]) == pytest.approx(f.ftf, rel=1e-12)
    assert float(v["f_r_hz"]) == pytest.approx(truth.speed / (2 * math.pi), rel=1e-12)
    assert v["fault.type"] == d.kind == "inner" and v["fault_count"] == "1"
    assert float(v["fault.diameter_m"]) == d.diameter and v["health"] == "faulty"
    assert v["fault.bearing"] == d.bearing and float(v["fault.onset_s"]) == 0.0
    assert f"{d.diameter * 1e3:.3f} mm" in main["message"]
    fv = values(fault)
    assert fault["level"] == m.WARN and fault["name"] == "/rig: fault 0"
    assert fv["expected_line"] == "BPFI"
    assert float(fv["expected_line_hz"]) == pytest.approx(f.bpfi, rel=1e-12)
    assert fv["ball_index"] == "-1" and fv["growing"] == "False"


@pytest.mark.parametrize("kind,line", [("outer", "BPFO"), ("ball", "2xBSF")])
def test_each_fault_kind_names_its_own_line(kind, line):
    cfg = paper_config(fault__type=kind)
    session = Session(cfg)
    truth = session.ground_truth()
    _, fault = m.MessageStream(cfg).ground_truth_message(truth).fields["status"]
    fv = values(fault)
    assert fv["expected_line"] == line and fv["type"] == kind
    if kind == "ball":
        assert fv["ball_index"] == str(cfg.fault.ball_index)


def test_a_healthy_rig_says_so():
    cfg = paper_config(fault__type="none")
    session = Session(cfg)
    msg = m.MessageStream(cfg).ground_truth_message(session.ground_truth(), log_time=4.0)
    (main,) = msg.fields["status"]
    v = values(main)
    assert main["level"] == m.OK and main["message"] == "healthy"
    assert v["fault.type"] == "none" and v["fault.onset_s"] == "-1.0"
    assert v["fault.diameter_m"] == v["fault.depth_m"] == "0.0" and v["fault.bearing"] == ""
    assert v["fault_count"] == "0" and msg.time == 4.0


def test_diagnostic_values_are_plain_text_whatever_their_type():
    msg = m.diagnostics("/hw", 1.25, [(m.ERROR, "n", "text", {
        "b": np.bool_(True), "i": np.int64(7), "f": np.float64(0.5), "s": "x", "p": 3,
        "q": False})])
    (st,) = msg.fields["status"]
    assert values(st) == {"b": "True", "i": "7", "f": "0.5", "s": "x", "p": "3", "q": "False"}
    assert st["level"] == m.ERROR and st["hardware_id"] == "/hw"
    assert msg.fields["header"]["stamp"] == m.stamp(1.25) and msg.topic == "/diagnostics"


def test_the_levels_are_diagnostic_msgs_own():
    assert (m.OK, m.WARN, m.ERROR) == (0, 1, 2)      # diagnostic_msgs/DiagnosticStatus


def test_imu_covariance_uses_the_noise_gain_of_the_decimation_filter():
    """sum h^2 of the filter, checked by Parseval and by white noise through it."""
    from scipy import signal
    dec = m.Decimator(48000, 1000.0, 2)
    _, h = signal.sosfreqz(dec.sos, worN=1 << 16)
    parseval = float(np.mean(np.abs(h) ** 2))       # (1/pi) integral over [0, pi]
    assert dec.noise_gain == pytest.approx(parseval, rel=1e-3)
    rng = np.random.default_rng(8)
    _, y = m.Decimator(48000, 1000.0, 2).process(0, rng.normal(size=(480_000, 2)))
    assert y[50:].var() == pytest.approx(dec.noise_gain, rel=0.05)


def test_the_first_fault_leads_and_growing_faults_say_so():
    import dataclasses
    inner = Session(paper_config()).ground_truth()
    outer = Session(paper_config(fault__type="outer", fault__diameter=0.002)).ground_truth()
    both = dataclasses.replace(inner, faults=inner.faults + outer.faults,
                               growing=frozenset({("outer", outer.faults[0].defect.bearing,
                                                   None)}))
    main, f0, f1 = m.MessageStream(paper_config()).ground_truth_message(both).fields["status"]
    v = values(main)
    assert v["fault.type"] == "inner" and v["fault_count"] == "2"
    assert float(v["fault.diameter_m"]) == inner.faults[0].defect.diameter
    assert v["health"] == "fault growing" and main["message"].endswith("(growing)")
    assert values(f0)["growing"] == "False" and values(f1)["growing"] == "True"
    lz = inner.faults[0].load_fraction
    assert 0 < lz < 1
    assert float(values(f0)["load_zone_fraction"]) == round(lz, 6)
    assert float(values(f1)["load_zone_fraction"]) == 1.0     # outer at 270 deg: always loaded


def test_a_growing_ball_is_known_by_its_ball():
    import dataclasses
    cfg = paper_config(fault__type="ball")
    truth = Session(cfg).ground_truth()
    d = truth.faults[0].defect
    grown = dataclasses.replace(truth, growing=frozenset({("ball", d.bearing, d.ball_index)}))
    _, f = m.MessageStream(cfg).ground_truth_message(grown).fields["status"]
    assert values(f)["growing"] == "True"
    other = dataclasses.replace(truth, growing=frozenset({("ball", d.bearing, None)}))
    _, f = m.MessageStream(cfg).ground_truth_message(other).fields["status"]
    assert values(f)["growing"] == "False"


def test_messages_are_values():
    msg = m.diagnostics("/hw", 0.0, [])
    with pytest.raises(AttributeError):
        msg.topic = "/elsewhere"


def test_the_imu_filter_is_an_8th_order_butterworth_at_0_4_of_its_rate():
    """|H| = 1 / sqrt(1 + (tan(pi f / fs) / tan(pi fc / fs))^16) beyond the corner too."""
    fs, rate = 48000, 1000.0
    fc = 0.4 * rate
    for f in (450.0, 600.0):
        _, y = m.Decimator(fs, rate, 2).process(
            0, np.sin(2 * np.pi * f * np.arange(2 * fs) / fs)[:, None].repeat(2, axis=1))
        gain = math.sqrt(2) * y[y.shape[0] // 2:, 0].std()
        theory = 1 / math.sqrt(1 + (math.tan(math.pi * f / fs) / math.tan(math.pi * fc / fs))
                               ** 16)
        assert gain == pytest.approx(theory, rel=0.03), f
