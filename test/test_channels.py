"""Every channel of a Block is the quantity its name says, checked by the equations of motion.

The kernel writes one row per sample; ``CHANNELS`` maps names to its columns.
These tests hold each channel to physics instead of to the map: displacement
differentiates to velocity, velocity to acceleration, and each bearing's
acceleration, force, velocity and the disk's displacement satisfy that
bearing's equation of motion (model.md) at every sample.
"""

import numpy as np
import pytest

from bearing_sim_ros.physics import kernel
from bearing_sim_ros.rig.session import CHANNEL_COLUMNS, OUTPUT_CHANNELS, Session, concatenate

from conftest import paper_config


@pytest.fixture(scope="module")
def run():
    session = Session(paper_config())
    session.advance(4800)                            # away from the start
    return session, concatenate([session.advance(960) for _ in range(5)])


def test_every_channel_has_its_documented_shape(run):
    _, data = run
    n = data["t"].size
    assert set(OUTPUT_CHANNELS) <= set(data)
    for name in OUTPUT_CHANNELS:
        cols = CHANNEL_COLUMNS[name]
        assert data[name].shape == ((n,) if cols == 0 else (n, cols)), name
        assert np.all(np.isfinite(data[name])), name
    assert CHANNEL_COLUMNS["t"] == 0 and data["t"].shape == (n,)


def derivative(x, fs):
    return (x[2:] - x[:-2]) * fs / 2.0


@pytest.mark.parametrize("where", ["left", "disk", "right"])
def test_displacement_differentiates_to_velocity(run, where):
    _, data = run
    v = data[f"{where}/velocity"]
    dv = derivative(data[f"{where}/displacement"], 48000)
    # RMS, not max: a central difference is coarse across an impact.
    err = np.sqrt(np.mean((dv - v[1:-1]) ** 2) / np.mean(v[1:-1] ** 2))
    assert err < 0.02, where
    assert not np.allclose(data[f"{where}/displacement"], 0.0)


@pytest.mark.parametrize("where", ["left", "right"])
def test_velocity_differentiates_to_acceleration(run, where):
    _, data = run
    a = data[f"{where}/accel_true"]
    da = derivative(data[f"{where}/velocity"], 48000)
    # Impacts make the acceleration rough; compare the smooth part by correlation.
    for c in range(2):
        assert np.corrcoef(da[:, c], a[1:-1, c])[0, 1] > 0.95, (where, c)


@pytest.mark.parametrize("where", ["left", "right"])
def test_each_bearing_obeys_its_equation_of_motion(run, where):
    """m a = F - c v - k (x - x_disk) - m g y at every sample (model.md, section 2)."""
    session, data = run
    p = session.model.params
    P = kernel.P
    m = p[P[f"m_{where}"]]
    k, c, g = p[P["k"]], p[P["c_bearing"]], p[P["g"]]
    x = data[f"{where}/displacement"]
    rhs = (data[f"{where}/force"] - c * data[f"{where}/velocity"]
           - k * (x - data["disk/displacement"])) / m
    rhs[:, 1] -= g
    scale = np.abs(data[f"{where}/accel_true"]).max()
    assert np.abs(rhs - data[f"{where}/accel_true"]).max() < 1e-9 * scale
    # The bearing carries the rotor: its vertical force balances about half the weight.
    assert data[f"{where}/force"][:, 1].mean() > 0


def test_the_shaft_angle_advances_at_the_shaft_speed_and_the_cage_at_its_ratio(run):
    session, data = run
    fs = 48000
    dphi = np.diff(data["shaft/angle"]) * fs
    assert dphi == pytest.approx(data["shaft/speed"][:-1], rel=1e-6)
    dcage = np.unwrap(data["cage/angle"])
    ratio = (dcage[-1] - dcage[0]) / (data["shaft/angle"][-1] - data["shaft/angle"][0])
    assert ratio == pytest.approx(session._cage_ratio, rel=1e-6)


@pytest.mark.parametrize("oversample", [1, 3])
def test_a_speed_command_ramps_from_the_output_sample_it_was_given_at(oversample):
    cfg = paper_config(sampling__oversample=oversample)
    session = Session(cfg)
    before = session.advance(960)
    w0 = float(before.channels["shaft/speed"][-1])
    session.set_speed(w0 + 10.0)
    after = session.advance(960)
    speed = after.channels["shaft/speed"]
    a = cfg.speed.max_acceleration
    expected = w0 + a * np.arange(960) / cfg.sampling.rate
    assert speed == pytest.approx(np.minimum(expected, w0 + 10.0), rel=1e-12)


@pytest.mark.parametrize("oversample", [1, 2])
def test_a_ramp_rate_change_keeps_the_speed_continuous(oversample):
    cfg = paper_config(sampling__oversample=oversample)
    session = Session(cfg)
    session.set_speed(session.speed + 30.0)
    first = session.advance(960).channels["shaft/speed"]
    session.set_max_acceleration(50.0)
    second = session.advance(960).channels["shaft/speed"]
    step = 1.0 / cfg.sampling.rate
    assert second[0] == pytest.approx(first[-1] + cfg.speed.max_acceleration * step, rel=1e-12)
    assert np.diff(second) == pytest.approx(np.full(959, 50.0 * step), rel=1e-9)


def test_run_covers_the_duration_exactly_in_blocks_with_a_short_last_one():
    session = Session(paper_config())
    sizes = [b.n for b in session.run(0.05, block_size=1000)]     # 2400 samples
    assert sizes == [1000, 1000, 400] and session.sample == 2400
    assert [b.n for b in Session(paper_config()).run(0.04)] == [960, 960]


def test_the_step_counter_counts_rk4_steps_from_zero():
    session = Session(paper_config())
    assert session.steps == 0
    session.advance(480)
    # One step per sample at least (max_step 2.1e-5 s > 1/48000 s), a few more at
    # defect-window edges.
    assert 480 <= session.steps < 480 * 1.2


@pytest.mark.parametrize("bad", [-1e-6, 1.1e-3, float("nan"), float("inf")])
def test_an_eccentricity_outside_0_to_1_mm_is_refused(bad):
    from bearing_sim_ros.physics.params import ParameterError
    session = Session(paper_config())
    with pytest.raises(ParameterError, match=r"rotor.eccentricity = .*: must be >= 0 and "
                                             r"<= 0.001 m"):
        session.set_eccentricity(bad)


@pytest.mark.parametrize("good", [0.0, 1e-3])
def test_eccentricities_at_the_bounds_are_taken(good):
    session = Session(paper_config())
    session.set_eccentricity(good)
    assert session.model.params[kernel.P["e"]] == good


@pytest.mark.parametrize("fx,fy", [(2e5, 0.0), (0.0, float("nan")), (0.0, -1.5e5)])
def test_a_load_beyond_1e5_n_is_refused_naming_its_axis(fx, fy):
    from bearing_sim_ros.physics.params import ParameterError
    axis = "x" if fx else "y"
    with pytest.raises(ParameterError, match=f"rotor.external_load_{axis} = .*: must be within"):
        Session(paper_config()).set_load(fx, fy)


def test_an_outer_defect_outside_the_load_zone_is_named_with_where_the_zone_is():
    import math
    session = Session(paper_config(fault__type="outer", fault__start_angle=math.pi / 2))
    (line,) = session.unloaded_faults()
    assert line.startswith("outer defect on the right bearing at fault.start_angle = 1.5708")
    assert "(90 deg) lies outside the load zone at rest, whose middle is at" in line
    assert line.endswith(": it makes no impacts")
    middle = float(line.split("middle is at ")[1].split(" rad")[0])
    assert middle == pytest.approx(3 * math.pi / 2, abs=0.05)     # gravity: straight down
    assert "(270 deg)" in line
    assert session.ground_truth().faults[0].loaded is False
    assert Session(paper_config(fault__type="outer")).unloaded_faults() == []


@pytest.mark.parametrize("bad", [0.0, -5.0, float("nan"), float("inf")])
def test_a_ramp_rate_that_is_not_positive_and_finite_is_refused(bad):
    from bearing_sim_ros.physics.params import ParameterError
    session = Session(paper_config())
    with pytest.raises(ParameterError, match=r"speed.max_acceleration = .*: must be > 0"):
        session.set_max_acceleration(bad)


def test_loads_at_the_bound_are_taken_and_just_beyond_refused():
    from bearing_sim_ros.physics.params import ParameterError
    session = Session(paper_config())
    session.set_load(1e5, -1e5)
    assert session.model.params[kernel.P["load_x"]] == 1e5
    with pytest.raises(ParameterError, match="external_load_x"):
        session.set_load(100000.5, 0.0)


def test_with_an_ideal_sensor_the_accelerometer_reads_the_true_acceleration():
    session = Session(paper_config(sensor__noise_stddev=0.0))
    data = concatenate([session.advance(960) for _ in range(2)])
    for b in ("left", "right"):
        assert np.array_equal(data[f"{b}/accel"], data[f"{b}/accel_true"]), b


def test_a_run_with_cage_slip_is_the_same_however_it_is_cut():
    cfg = paper_config(bearing__slip_stddev=0.02, bearing__slip_correlation_time=0.005)

    def cut(sizes):
        session = Session(cfg)
        session.set_speed(session.speed + 40.0)       # ramping, so the acceleration matters
        return concatenate([session.advance(n) for n in sizes])

    whole = cut([2400])
    parts = cut([960, 7, 433, 1000])
    for name in ("cage/angle", "right/accel", "shaft/speed"):
        assert np.allclose(parts[name], whole[name], rtol=0, atol=1e-12 * np.abs(
            whole[name]).max()), name
    assert np.std(np.diff(np.unwrap(whole["cage/angle"]))) > 0     # slip is on


def test_faults_at_start_have_onset_zero_and_a_left_defect_its_own_load_zone():
    right = Session(paper_config()).ground_truth().faults[0]
    left = Session(paper_config(fault__bearing="left")).ground_truth().faults[0]
    assert right.onset == 0.0 == left.onset
    assert left.defect.bearing == "left"
    # A symmetric rotor: both journals sit alike, so their load zones match.
    assert left.load_fraction == pytest.approx(right.load_fraction, rel=0.02)
    assert 0 < left.load_fraction < 1


def test_a_kept_defect_keeps_its_onset_and_a_ball_defect_moved_to_another_ball_does_not():
    from bearing_sim_ros.rig.session import defects_from
    inner = Session(paper_config())
    inner.advance(4800)
    inner.set_faults(defects_from(paper_config(fault__ball_index=3).fault))   # inner again
    assert inner.ground_truth().faults[0].onset == 0.0
    ball = Session(paper_config(fault__type="ball", fault__ball_index=0))
    ball.advance(4800)
    ball.set_faults(defects_from(paper_config(fault__type="ball", fault__ball_index=3).fault))
    assert ball.ground_truth().faults[0].onset == pytest.approx(0.1)


def test_the_unloaded_message_gives_the_angle_in_degrees_from_0_to_360():
    import math
    session = Session(paper_config(fault__type="outer", fault__start_angle=-1.5 * math.pi))
    (line,) = session.unloaded_faults()
    assert "(90 deg) lies outside the load zone" in line


def test_with_slip_the_cage_still_turns_at_its_kinematic_speed_on_average():
    sigma = 0.02
    cfg = paper_config(bearing__slip_stddev=sigma, bearing__slip_correlation_time=0.002)
    session = Session(cfg)
    data = concatenate([session.advance(960) for _ in range(25)])        # 0.5 s
    wc = np.diff(np.unwrap(data["cage/angle"])) * 48000
    kinematic = session._cage_ratio * data["shaft/speed"][:-1]
    rel = wc / kinematic - 1.0
    assert abs(rel.mean()) < 0.01
    assert rel.std() == pytest.approx(sigma, rel=0.3)


def test_every_unloaded_defect_is_reported_not_only_the_first():
    cfg = paper_config(fault__additional=["outer left 0.5e-3 angle=1.5708",
                                          "outer right 0.5e-3 angle=1.5708"])
    lines = Session(cfg).unloaded_faults()        # the inner defect is loaded, both outer not
    assert [x.split(" at ")[0] for x in lines] == ["outer defect on the left bearing",
                                                    "outer defect on the right bearing"]
    assert all("at fault.start_angle = 1.5708 rad (90 deg)" in x for x in lines)


@pytest.mark.parametrize("speed", [0.0, 0.5])
def test_slow_and_zero_speed_commands_are_taken(speed):
    session = Session(paper_config())
    session.set_speed(speed)
    assert session.ramp.target == speed
