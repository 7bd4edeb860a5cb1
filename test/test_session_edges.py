"""The session at its edges: commands on their limits, the step it really takes,
cage slip as a process, oversampled speed, unequal bearings, and what a
consumer is handed.
"""

import dataclasses
import math

import numpy as np
import pytest

from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.physics.defects import load_zone_fraction
from bearing_sim_ros.physics.params import ParameterError
from bearing_sim_ros.rig.session import (IntegratorError, Session, SpeedCommandError,
                                        concatenate)

from conftest import FS, ROOT, paper_config


# -- commands on their limits ---------------------------------------------------------------

def test_a_speed_command_of_exactly_speed_max_is_taken():
    session = Session(paper_config())
    session.set_speed(1000.0)
    assert session.ramp.target == 1000.0
    with pytest.raises(SpeedCommandError, match="speed command 1000.001"):
        session.set_speed(1000.001)


def test_a_slow_ramp_rate_below_one_is_taken():
    session = Session(paper_config())
    session.set_max_acceleration(0.5)
    session.set_speed(301.0)
    session.advance(FS)                       # 1 s at 0.5 rad/s^2
    assert session.speed == pytest.approx(300.5, abs=1e-9)
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ParameterError, match="speed.max_acceleration"):
            session.set_max_acceleration(bad)


def test_zero_samples_is_refused():
    session = Session(paper_config())
    with pytest.raises(ValueError, match="n_samples = 0: must be >= 1"):
        session.advance(0)
    assert session.advance(1).n == 1


def test_the_mount_and_daq_are_fixed_once_running_the_noise_is_not():
    cfg = paper_config(sensor__daq_range=500.0, sensor__daq_bits=16)
    session = Session(cfg)
    for key, value in (("mount_frequency", 20e3), ("mount_damping", 0.1),
                       ("daq_range", 400.0), ("daq_bits", 12)):
        changed = dataclasses.replace(cfg.sensor, **{key: value})
        with pytest.raises(ParameterError, match=f"sensor.{key}: fixed once the rig runs"):
            session.set_sensor(changed)
    session.set_sensor(dataclasses.replace(cfg.sensor, noise_stddev=2.0))
    b = session.advance()
    noise = b["right/accel"] - b["right/accel_true"]
    assert np.std(noise) == pytest.approx(2.0, rel=0.1)


# -- the step it really takes -----------------------------------------------------------------

def journal_mass_for_limit(target):
    """Journal mass (kg, both) at which the RK4 step limit of the paper's rig is ``target`` (s).

    Light journals on the stiff contacts make the top mode; its limit grows with the mass.
    """
    lo, hi = 1e-4, 4.0
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        session = Session(paper_config(rotor__bearing_mass_left=mid,
                                       rotor__bearing_mass_right=mid, sampling__max_step=1e-7))
        limit = session.model.step_limit(session.state).max_step
        lo, hi = (lo, mid) if limit > target else (mid, hi)
    return hi


def test_the_step_taken_is_the_shorter_of_max_step_and_one_sample():
    """A mode whose limit lies between 1/48 kHz (20.83 us) and max_step (21 us): stepping
    at one sample is stable, so 48 kHz runs; at 40 kHz the step is max_step, refused."""
    m = journal_mass_for_limit(2.09e-5)
    light = {"rotor__bearing_mass_left": m, "rotor__bearing_mass_right": m,
             "sampling__max_step": 2.1e-5}
    Session(paper_config(**light)).advance(10)
    with pytest.raises(ParameterError, match=r"sampling.max_step = 2.1e-05: the step of 2.1e-05 "
                                             r"s is unstable .* largest stable sampling."
                                             r"max_step is 2.09e-05 s"):
        Session(paper_config(**light, sampling__rate=40000))


@pytest.mark.parametrize("index", range(6))
def test_a_block_that_leaves_the_range_in_any_position_is_refused(monkeypatch, index):
    from bearing_sim_ros.rig import session as simulation

    session = Session(paper_config())
    before = session.state.copy()
    real = simulation.kernel.advance

    def throws_one_position(y, *args):
        steps = real(y, *args)
        y[index] = 1.5e-3 * (1 if index % 2 else -1)
        return steps

    monkeypatch.setattr(simulation.kernel, "advance", throws_one_position)
    with pytest.raises(IntegratorError, match="diverged"):
        session.advance()
    assert np.array_equal(session.state, before) and session.sample == 0


def test_warm_up_compiles_without_moving_the_rig():
    session = Session(paper_config())
    snapshot = (session.state.copy(), session.angles.copy(), session._phase.copy(),
                session.sample, session.seq)
    took = session.warm_up()
    assert 0.0 < took < 120.0
    assert np.array_equal(snapshot[0], session.state)
    assert np.array_equal(snapshot[1], session.angles)
    assert np.array_equal(snapshot[2], session._phase)
    assert (session.sample, session.seq) == snapshot[3:]


# -- cage slip, as the process it is ------------------------------------------------------

def cage_speeds(data, w0_cage):
    """Cage speed at every sample start (rad/s), from the cage angle channel alone.

    Within a sample the cage speed is linear, so the angle grows by h (wc_j + wc_j+1) / 2;
    from the known start speed the recursion gives every later one.
    """
    h = 1.0 / FS
    steps = np.diff(np.unwrap(data["cage/angle"]))
    wc = np.empty(steps.size + 1)
    wc[0] = w0_cage
    for j, d in enumerate(steps):
        wc[j + 1] = 2.0 * d / h - wc[j]
    return wc


def test_cage_slip_is_a_gauss_markov_process_continuous_through_ramps_and_blocks():
    sigma, tau = 0.02, 0.005
    cfg = paper_config(bearing__slip_stddev=sigma, bearing__slip_correlation_time=tau,
                       speed__max_acceleration=1e5, sensor__seed=4)
    session = Session(cfg)
    blocks = [session.advance(700)]
    session.set_speed(409.375)                # 52.5 samples at 1e5 rad/s^2: ends mid-sample,
    # inside a 3-sample block. Blocks of 1, 2 and 3 samples there: a block's last sample
    # then differs from its others, and every block edge must carry the cage speed on.
    blocks += [session.advance(n) for n in [1, 2, 3] * 12]
    blocks += [session.advance(700) for _ in range(70)]
    data = concatenate(blocks)
    kappa = session._cage_ratio
    wc = cage_speeds(data, kappa * 300.0)
    eps = wc / (kappa * data["shaft/speed"]) - 1.0
    phi = math.exp(-1.0 / (FS * tau))
    fitted = np.sum(eps[1:] * eps[:-1]) / np.sum(eps[:-1] ** 2)
    assert fitted == pytest.approx(phi, abs=1.5e-3)
    innovation = eps[1:] - phi * eps[:-1]
    assert np.std(innovation) == pytest.approx(sigma * math.sqrt(1 - phi ** 2), rel=0.1)
    assert np.std(eps) == pytest.approx(sigma, rel=0.35)


def test_without_slip_the_cage_follows_the_shaft_exactly_through_a_ramp():
    session = Session(paper_config(speed__max_acceleration=1e5))
    session.advance(500)
    session.set_speed(350.0)
    data = concatenate([session.advance(700) for _ in range(4)])
    shaft = np.unwrap(data["shaft/angle"])
    cage = np.unwrap(data["cage/angle"])
    kappa = session._cage_ratio
    assert np.max(np.abs((cage - cage[0]) - kappa * (shaft - shaft[0]))) < 1e-9


def test_oversampled_speed_is_read_at_the_output_sample():
    session = Session(paper_config(sampling__oversample=4, speed__max_acceleration=1000.0))
    session.set_speed(400.0)
    block = session.advance(480)              # 10 ms at 1000 rad/s^2
    assert session.speed == pytest.approx(310.0, abs=1e-9)
    assert block["shaft/speed"][-1] == pytest.approx(300.0 + 1000.0 * 479 / FS, abs=1e-9)
    assert session.ground_truth().speed == session.speed


# -- unequal bearings ---------------------------------------------------------------------

def test_each_defect_is_judged_by_its_own_bearings_rest_load():
    """With a heavy left journal and a side load the two rest positions differ; the
    load zone share and the unloaded warning of each defect use its own bearing's."""
    cfg = paper_config(rotor__bearing_mass_left=60.0, rotor__external_load_x=900.0,
                       fault__type="inner", fault__bearing="right",
                       fault__additional=["inner left 3e-4", "outer left 3e-4 angle=3.1416"])
    session = Session(cfg)
    rest = session.state
    gamma = cfg.bearing.clearance
    right, left, outer = session.faults
    assert right.load_fraction == pytest.approx(
        load_zone_fraction(right.defect, rest[0], rest[1], gamma), rel=1e-12)
    assert left.load_fraction == pytest.approx(
        load_zone_fraction(left.defect, rest[4], rest[5], gamma), rel=1e-12)
    assert abs(left.load_fraction - right.load_fraction) > 0.02
    (line,) = session.unloaded_faults()
    middle = math.atan2(rest[5], rest[4]) % (2 * math.pi)
    assert f"whose middle is at {middle:.4f} rad" in line
    assert abs(middle - math.atan2(rest[1], rest[0]) % (2 * math.pi)) > 1e-3


# -- what a consumer is handed ------------------------------------------------------------

def test_blocks_and_ground_truth_cannot_be_changed_by_a_consumer():
    session = Session(paper_config())
    block = session.advance(10)
    truth = session.ground_truth()
    for obj, name in ((block, "seq"), (truth, "speed"), (truth.faults[0], "onset")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, 0)
    assert not truth.healthy and truth.health == "faulty"
    healthy = Session(paper_config(fault__type="none")).ground_truth()
    assert healthy.healthy and healthy.health == "healthy"


def test_a_session_makes_only_the_streams_its_parts_draw_from():
    quiet = Session(paper_config(sensor__noise_stddev=0.0, fault__type="none"))
    quiet.advance()
    assert sorted(quiet._rngs._made) == []                    # a bias of no spread: no draw
    noisy = Session(paper_config(sensor__noise_stddev=0.1, fault__type="none"))
    noisy.advance()
    assert sorted(noisy._rngs._made) == ["noise"]
    biased = Session(paper_config(sensor__bias_stddev=0.1, fault__type="none"))
    assert sorted(biased._rngs._made) == ["bias"]             # drawn at the chain's start


def compiled_overloads():
    """Every numba dispatcher of the package and how many signatures it has compiled."""
    import sys

    from numba.core.registry import CPUDispatcher

    return {(name, attr): len(value.overloads)
            for name, module in list(sys.modules.items())
            if name.startswith("bearing_sim_ros") and module is not None
            for attr, value in list(vars(module).items()) if isinstance(value, CPUDispatcher)}


@pytest.mark.parametrize("preset", ["paper_jis6306", "cwru_realistic_12k"])
def test_a_rig_warmed_up_compiles_nothing_in_its_first_blocks(preset):
    """What a colcon install meets (no ahead-of-time twins; the suite's JIT run): every
    compiled part of a block is compiled before the first paced block, and the rig has
    not moved. With the twins in use the dispatchers stay as they were too."""
    from bearing_sim_ros.rig.frontend import Rig

    rig = Rig(load_config(ROOT / "config" / f"{preset}.yaml"))
    fresh = Rig(rig.config)
    rig.warm_up()
    assert rig.session.sample == 0 and rig.session.seq == 0
    before = compiled_overloads()
    first, _ = rig.step()
    rig.step()
    assert compiled_overloads() == before
    twin, _ = fresh.step()                     # the warm-up drew nothing from its streams
    for name, values in first.channels.items():
        assert np.array_equal(values, twin.channels[name]), name
