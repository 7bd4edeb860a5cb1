"""Scenarios: events at their times, growth laws, determinism, errors, regeneration."""

import math

import numpy as np
import pytest

from bearing_sim_ros import cli
from bearing_sim_ros.io.bag import open_bag
from bearing_sim_ros.rig.frontend import Rig
from bearing_sim_ros.rig.scenario import ScenarioError, loads_scenario

from conftest import PAPER, paper_config

BLOCK = 960 / 48000

TEXT = """
name: test
events:
  - {at: 0.5, speed: 400.0}
  - {at: 1.0, fault: {type: inner, bearing: right, diameter: 2.0e-4, name: spall}}
  - {at: 1.2, grow: {fault: spall, to: 1.0e-3, over: 2.0, law: linear}}
  - {at: 1.0, fault: {type: outer, bearing: left, diameter: 1.0e-4, name: pit}}
  - {at: 1.2, grow: {fault: pit, to: 8.0e-4, over: 2.0, law: exponential}}
  - {at: 2.0, unbalance: 3.0e-5}
  - {at: 2.5, load: {y: -500.0}}
  - {at: 3.5, clear: pit}
  - {at: 3.7, ramp: {to: 100.0, rate: 50.0}}
"""


def run(text, seconds, **overrides):
    rig = Rig(paper_config(fault__type="none", **overrides), scenario=loads_scenario(text))
    trace = []
    for _ in range(int(round(seconds / BLOCK))):
        block, messages = rig.step()
        truth = rig.session.ground_truth()
        trace.append((block, truth, {f.defect.kind: f.defect.diameter for f in truth.faults},
                      rig.session.model.params.copy()))
    return rig, trace


@pytest.fixture(scope="module")
def trace():
    return run(TEXT, 6.0)[1]


def at(trace, t):
    """The block that starts at t (a block boundary)."""
    k = int(round(t / BLOCK))
    return trace[k]


def test_speed_event_applies_at_its_block(trace):
    before, after = at(trace, 0.48), at(trace, 0.5)
    assert before[1].target_speed == 300.0 and after[0]["shaft/speed"][0] == 300.0
    assert after[0]["shaft/speed"][-1] > 300.0           # ramping from the 0.5 s block on
    assert at(trace, 2.0)[0]["shaft/speed"][0] == 400.0  # 100 rad/s at 100 rad/s^2: 1 s


def test_fault_onset_recorded_at_event_time(trace):
    assert at(trace, 0.98)[1].faults == ()
    faults = at(trace, 1.0)[1].faults
    assert [(f.defect.kind, f.onset) for f in faults] == [("inner", 1.0), ("outer", 1.0)]
    assert at(trace, 1.0)[1].health == "faulty"
    assert at(trace, 1.5)[1].health == "fault growing"


@pytest.mark.parametrize("t", [1.2, 1.7, 2.2, 2.9, 3.2])
def test_growth_follows_its_law(trace, t):
    x = min((t - 1.2) / 2.0, 1.0)
    sizes = at(trace, t)[2]
    assert sizes["inner"] == pytest.approx(2e-4 + (1e-3 - 2e-4) * x, rel=1e-12)
    assert sizes["outer"] == pytest.approx(1e-4 * 8.0 ** x, rel=1e-12)


def test_growth_keeps_the_onset_and_ends(trace):
    assert at(trace, 3.0)[1].faults[0].onset == 1.0
    assert at(trace, 3.3)[1].health == "faulty"          # growth over at 3.2 s
    assert at(trace, 3.3)[2]["inner"] == pytest.approx(1e-3)


def test_unbalance_load_clear_and_ramp(trace):
    from bearing_sim_ros.physics.kernel import P
    assert at(trace, 1.98)[3][P["e"]] == 1e-5 and at(trace, 2.0)[3][P["e"]] == 3e-5
    assert at(trace, 2.48)[3][P["load_y"]] == 0.0 and at(trace, 2.5)[3][P["load_y"]] == -500.0
    assert "outer" in at(trace, 3.48)[2] and "outer" not in at(trace, 3.5)[2]
    w = np.concatenate([b[0]["shaft/speed"] for b in trace])
    t = np.arange(w.size) / 48000
    falling = (t > 3.72) & (t < 9.0) & (w > 100.0)
    slope = np.diff(w[falling]) * 48000
    assert slope.max() == pytest.approx(-50.0, rel=1e-6)  # the ramp's own rate


def test_the_load_moves_the_journal(trace):
    y_before = at(trace, 2.4)[0]["right/displacement"][:, 1].mean()
    y_after = at(trace, 3.4)[0]["right/displacement"][:, 1].mean()
    assert y_after < y_before - 0.2e-6        # 500 N more downwards compresses the contact


def test_same_scenario_same_run():
    a = run(TEXT, 3.0, sensor__noise_stddev=0.5, bearing__slip_stddev=0.01, sensor__seed=3)[1]
    b = run(TEXT, 3.0, sensor__noise_stddev=0.5, bearing__slip_stddev=0.01, sensor__seed=3)[1]
    for x, y in zip(a, b):
        assert np.array_equal(x[0]["right/accel"], y[0]["right/accel"])


def test_ground_truth_message_reports_health_and_growth():
    rig, trace = run(TEXT, 2.0)
    gts = [m for b in [rig.step() for _ in range(5)] for m in b[1] if m.topic == "ground_truth"]
    assert gts, "ground truth goes out at least every 0.1 s while a defect grows"
    values = {v["key"]: v["value"] for v in gts[-1].fields["status"][0]["values"]}
    assert values["health"] == "fault growing"
    fault0 = {v["key"]: v["value"] for v in gts[-1].fields["status"][1]["values"]}
    assert fault0["growing"] == "True" and float(fault0["onset_s"]) == 1.0


@pytest.mark.parametrize("text,message", [
    ("events: [{at: 1.0, jump: 3}]", "expected exactly one of speed, ramp"),
    ("events: [{speed: 3}]", "expected a mapping with 'at'"),
    ("events: [{at: -1, speed: 3}]", "events[0].at = -1"),
    ("events: [{at: 1, speed: .nan}]", "events[0].speed = nan"),
    ("events: [{at: 1, fault: {type: inner, bearing: top, diameter: 1e-4}}]",
     "fault.bearing = 'top'"),
    ("events: [{at: 1, grow: {fault: x, to: 1e-3, over: 1, law: cubic}}]", "law = 'cubic'"),
    ("events: [{at: 1, ramp: {to: 100}}]", "missing 'rate'"),
    ("name: x\nevent: []", "expected a mapping with an 'events' list"),
    ("events: [{at: 1, speed: 3}\n", "malformed YAML"),
])
def test_bad_scenarios_are_named(text, message):
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        loads_scenario(text, source="s.yaml")


def test_events_that_cannot_apply_say_so():
    rig = Rig(paper_config(fault__type="none"), scenario=loads_scenario(
        "events: [{at: 0.0, grow: {fault: nothing, to: 1e-3, over: 1}}]"))
    with pytest.raises(ScenarioError, match="no fault named 'nothing'"):
        rig.step()
    rig = Rig(paper_config(), scenario=loads_scenario("events: [{at: 0.0, speed: 5000}]"))
    with pytest.raises(ScenarioError, match="5000"):
        rig.step()


def test_cli_scenario_recording_regenerates_bit_identical(tmp_path):
    sc = tmp_path / "s.yaml"
    sc.write_text(TEXT)
    bag = tmp_path / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "4", "-q", "--scenario", str(sc),
                     "--set", "fault.type=none", "--record", str(bag)]) == 0
    sc.unlink()                                  # the recording carries the scenario
    out = tmp_path / "again"
    assert cli.main(["regenerate", str(bag), str(out)]) == 0
    a = [(m.topic, m.log_time, m.data) for m in open_bag(bag).messages()]
    b = [(m.topic, m.log_time, m.data) for m in open_bag(out).messages()]
    assert a == b


@pytest.mark.ros
def test_node_runs_a_scenario(tmp_path):
    from bearing_sim_ros.ros.convert import diagnostic_values
    from rig_harness import in_process_rig

    sc = tmp_path / "s.yaml"
    sc.write_text("events:\n  - {at: 0.3, fault: {type: outer, bearing: left, "
                  "diameter: 5.0e-4}}\n")
    with in_process_rig(real_time_factor=5.0, fault__type="none", scenario=str(sc)) as (
            rig, probe, rec, spin):
        def outer_truth():
            return [m for m in rec["/bearing_sim/ground_truth"]
                    if diagnostic_values(m.status[0])["fault.type"] == "outer"]
        spin(lambda: outer_truth())
        values = diagnostic_values(outer_truth()[0].status[0])
        assert values["fault.bearing"] == "left" and float(values["fault.onset_s"]) == 0.3
