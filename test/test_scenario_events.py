"""Scenario files event by event: how each value is read and bounded, what each
event does to the rig when it fires, and how long a scenario lasts.
"""

import math

import pytest

from bearing_sim_ros.rig.frontend import Rig
from bearing_sim_ros.rig.scenario import ScenarioError, loads_scenario

from conftest import paper_config

FS = 48000
BLOCK = 960 / FS


def one(event):
    """The parsed data of a one-event scenario."""
    (e,) = loads_scenario("events: [" + event + "]").events
    return e


def refused(event, message):
    with pytest.raises(ScenarioError, match=message):
        loads_scenario("events: [" + event + "]", source="s.yaml")


# -- values ---------------------------------------------------------------------------

def test_numbers_may_be_written_as_text_but_must_be_numbers():
    assert one("{at: '0.5', speed: '120'}").data == {"to": 120.0}
    assert one("{at: 0.5, speed: 120}").at == 0.5
    refused("{at: 1, speed: fast}", r"s.yaml: events\[0\].speed = 'fast': expected a number")
    refused("{at: 1, speed: true}", r"events\[0\].speed = True: expected a number")
    refused("{at: 1, speed: [1]}", r"events\[0\].speed = \[1\]: expected a number")
    refused("{at: 1, speed: .inf}", r"events\[0\].speed = inf: must be finite")


@pytest.mark.parametrize("event,ok", [
    ("{at: 0, speed: 1}", True), ("{at: 1.0e7, speed: 1}", True),
    ("{at: 1.0000001e7, speed: 1}", False), ("{at: -1.0e-9, speed: 1}", False),
    ("{at: 1, speed: 0}", True), ("{at: 1, speed: 1.0e5}", True),
    ("{at: 1, speed: 100000.01}", False), ("{at: 1, speed: -0.01}", False),
    ("{at: 1, ramp: {to: 1.0e5, rate: 1.0e-6}}", True),
    ("{at: 1, ramp: {to: 10, rate: 0}}", False),
    ("{at: 1, ramp: {to: 100000.5, rate: 1}}", False),
    ("{at: 1, unbalance: 0}", True), ("{at: 1, unbalance: 1.0e-3}", True),
    ("{at: 1, unbalance: 1.0001e-3}", False), ("{at: 1, unbalance: -1.0e-9}", False),
    ("{at: 1, load: {x: -1.0e5, y: 1.0e5}}", True),
    ("{at: 1, load: {x: -100001}}", False), ("{at: 1, load: {y: 100001}}", False),
    ("{at: 1, grow: {fault: a, to: 1.0e-9, over: 1.0e-9}}", True),
    ("{at: 1, grow: {fault: a, to: 0, over: 1}}", False),
    ("{at: 1, grow: {fault: a, to: 1.0e-3, over: 0}}", False),
    ("{at: 1, ramp: {to: 0, rate: 1}}", True), ("{at: 1, ramp: {to: -0.5, rate: 1}}", False),
    ("{at: 1, fault: {type: inner, bearing: right, diameter: 1.0e-4, depth: 0}}", False),
    ("{at: 1, fault: {type: inner, bearing: right, diameter: 1.0e-4, angle: -6.2831}}", True),
    ("{at: 1, fault: {type: inner, bearing: right, diameter: 1.0e-4, angle: -6.3}}", False),
    ("{at: 1, load: {x: 100000.5}}", False), ("{at: 1, load: {y: -100000.5}}", False),
    ("{at: 1, load: {x: 99999.5, y: -99999.5}}", True),
])
def test_each_value_is_bounded_where_the_format_says(event, ok):
    if ok:
        one(event)
    else:
        refused(event, "must be finite and")


def test_an_event_names_exactly_one_known_kind():
    refused("{at: 1, speed: 3, unbalance: 1.0e-5}", r"expected exactly one of .* got speed, "
                                                    "unbalance")
    refused("{at: 1}", "got nothing")
    refused("{at: 1, jump: 2}", "got jump")
    refused("{at: 1, ramp: {to: 1, rate: 1, speed: 2}}", r"events\[0\].ramp: unknown key "
                                                        "'speed'; allowed: to, rate")
    refused("{at: 1, load: 5}", r"events\[0\].load: expected a mapping with x, y")
    refused("{at: 1, load: {z: 5}}", "unknown key 'z'")


def test_a_fault_event_fills_in_what_it_leaves_out():
    outer = one("{at: 1, fault: {type: outer, bearing: left, diameter: 3.0e-4}}")
    d = outer.data["defect"]
    assert (d.kind, d.bearing, d.diameter, d.depth, d.angle_mode) == (
        "outer", "left", 3e-4, 1e-3, "geometric")
    assert d.start_angle == 3 * math.pi / 2 and d.ball_index == 0
    assert outer.data["name"] == "fault0"
    inner = loads_scenario("events: [{at: 0, speed: 1}, {at: 1, fault: {type: inner, "
                           "bearing: right, diameter: 3.0e-4}}]").events[1]
    assert inner.data["defect"].start_angle == 0.0 and inner.data["name"] == "fault1"
    ball = one("{at: 1, fault: {type: ball, bearing: right, diameter: 3.0e-4, ball: 5, "
               "angle: 1.5, depth: 2.0e-4, mode: paper, name: spot}}").data
    assert (ball["defect"].ball_index, ball["defect"].start_angle, ball["defect"].depth,
            ball["defect"].angle_mode, ball["name"]) == (5, 1.5, 2e-4, "paper", "spot")
    refused("{at: 1, fault: {type: inner, bearing: right, diameter: 0}}",
            r"events\[0\].fault.diameter = 0: must be finite and > 0")
    refused("{at: 1, fault: {type: inner, bearing: right, diameter: 1.0e-4, mode: exact}}",
            r"events\[0\].fault: fault.angle_mode = 'exact'")
    refused("{at: 1, fault: {type: inner, bearing: right, diameter: 1.0e-4, angle: 7}}",
            r"events\[0\].fault.angle = 7")


def test_load_defaults_to_zero_on_the_axis_not_given():
    assert one("{at: 1, load: {y: -300}}").data == {"x": 0.0, "y": -300.0}
    assert one("{at: 1, load: {x: 20}}").data == {"x": 20.0, "y": 0.0}


def test_a_file_may_wrap_its_scenario_in_one_key():
    s = loads_scenario("scenario:\n  name: w\n  events: [{at: 1, speed: 2}]\n")
    assert s.name == "w" and len(s.events) == 1
    with pytest.raises(ScenarioError, match="unknown key 'scenario'"):
        loads_scenario("scenario: {events: []}\nevents: [{at: 1, speed: 2}]\n")


def test_a_malformed_file_is_one_line_naming_the_line():
    with pytest.raises(ScenarioError) as err:
        loads_scenario("events:\n  - {at: 1, speed: 3\n", source="s.yaml")
    text = str(err.value)
    assert text.startswith("s.yaml: malformed YAML at line ") and "\n" not in text


# -- how long it lasts ----------------------------------------------------------------

def test_duration_is_the_last_event_or_the_end_of_the_last_growth():
    s = loads_scenario("events: [{at: 4, speed: 2}, {at: 1, grow: {fault: a, to: 1.0e-3, "
                       "over: 2.5}}, {at: 2, unbalance: 0}]")
    assert s.duration == 4.0
    s = loads_scenario("events: [{at: 1, speed: 2}, {at: 3, grow: {fault: a, to: 1.0e-3, "
                       "over: 2.5}}]")
    assert s.duration == 5.5
    assert loads_scenario("events: []").duration == 0.0
    assert [e.at for e in loads_scenario("events: [{at: 3, speed: 1}, {at: 1, speed: 2}]"
                                         ).events] == [1.0, 3.0]


def test_length_waits_for_every_ramp_from_where_the_last_one_left():
    s = loads_scenario("events: [{at: 1, speed: 400}, {at: 2, ramp: {to: 100, rate: 50}}, "
                       "{at: 2.5, unbalance: 1.0e-5}]")
    # 300 -> 400 at 100 rad/s^2 ends at 2 s; 400 -> 100 at 50 rad/s^2 ends at 8 s.
    assert s.length(300.0, 100.0) == pytest.approx(8.0)
    assert s.length(400.0, 100.0) == pytest.approx(8.0)
    assert loads_scenario("events: [{at: 1, speed: 250}]").length(300.0, 10.0) == \
        pytest.approx(6.0)


# -- what each event does when it fires ---------------------------------------------------

def rig_with(events, **overrides):
    return Rig(paper_config(**overrides), scenario=loads_scenario("events: [" + events + "]"))


def step_until(rig, t):
    while rig.session.time < t - 1e-12:
        rig.step()


def sizes(rig):
    return {(f.defect.kind, f.defect.bearing): f.defect.diameter for f in rig.session.faults}


def test_growing_a_fault_again_replaces_its_first_growth():
    rig = rig_with("{at: 0.0, grow: {fault: inner_right, to: 1.0e-3, over: 1.0}}, "
                   "{at: 0.1, grow: {fault: inner_right, to: 3.0e-4, over: 0.1}}")
    step_until(rig, 0.4)
    assert sizes(rig)[("inner", "right")] == pytest.approx(3e-4)
    assert rig.session.ground_truth().growing == frozenset()


def test_growth_reports_what_it_starts():
    rig = rig_with("{at: 0.0, grow: {fault: inner_right, to: 1.0e-3, over: 2.0, "
                   "law: exponential}}")
    texts = rig.scenario.apply(rig)
    assert texts == ["growth of inner_right: 0.5 -> 1 mm over 2 s (exponential)"]


def test_faults_are_referred_to_by_name_or_by_their_place_in_the_rig():
    rig = rig_with("{at: 0.0, fault: {type: outer, bearing: left, diameter: 2.0e-4}}, "
                   "{at: 0.02, grow: {fault: 1, to: 4.0e-4, over: 0.02}}, "
                   "{at: 0.06, clear: 0}")
    step_until(rig, 0.06)
    assert sizes(rig) == {("inner", "right"): 5e-4, ("outer", "left"): pytest.approx(4e-4)}
    rig.step()
    assert sizes(rig) == {("outer", "left"): pytest.approx(4e-4)}
    for ref in (1, 2, -1):
        bad = rig_with(f"{{at: 0.0, clear: {ref}}}")
        with pytest.raises(ScenarioError, match=f"fault {ref} does not exist .the rig has 1"):
            bad.step()


def test_a_cleared_fault_can_no_longer_be_grown():
    rig = rig_with("{at: 0.0, clear: inner_right}, "
                   "{at: 0.02, grow: {fault: inner_right, to: 1.0e-3, over: 1}}")
    rig.step()
    assert rig.session.faults == ()
    with pytest.raises(ScenarioError, match="no fault named 'inner_right' in the rig"):
        rig.step()


def test_clear_all_removes_every_fault_and_stops_every_growth():
    rig = rig_with("{at: 0.0, fault: {type: ball, bearing: left, diameter: 2.0e-4, name: b}}, "
                   "{at: 0.0, grow: {fault: b, to: 6.0e-4, over: 1.0}}, {at: 0.04, clear: all}")
    step_until(rig, 0.1)
    assert rig.session.faults == () and rig.session.ground_truth().growing == frozenset()
    assert rig.session.ground_truth().health == "healthy"


def test_a_growth_ending_inside_a_block_ends_exactly_at_its_target():
    rig = rig_with("{at: 0.0, grow: {fault: inner_right, to: 9.0e-4, over: 0.03}}")
    step_until(rig, 0.1)                        # 0.03 s is a block and a half
    assert sizes(rig)[("inner", "right")] == 9e-4


def test_a_growth_is_over_at_the_block_where_it_ends():
    rig = rig_with("{at: 0.0, grow: {fault: inner_right, to: 9.0e-4, over: 0.04}}")
    step_until(rig, 0.04)                       # two blocks: the last one starts at 0.02
    assert rig.session.ground_truth().health == "fault growing"
    rig.step()                                  # applied at t = 0.04, the growth's end
    assert rig.session.ground_truth().health == "faulty"
    assert sizes(rig)[("inner", "right")] == 9e-4


def test_clearing_one_growing_fault_leaves_the_others_growth_going():
    rig = rig_with("{at: 0.0, fault: {type: outer, bearing: left, diameter: 2.0e-4, "
                   "name: pit}}, {at: 0.0, grow: {fault: pit, to: 6.0e-4, over: 0.2}}, "
                   "{at: 0.0, grow: {fault: inner_right, to: 9.0e-4, over: 0.2}}, "
                   "{at: 0.1, clear: inner_right}")
    step_until(rig, 0.2)
    rig.step()
    assert sizes(rig) == {("outer", "left"): pytest.approx(6e-4)}


def test_length_counts_ramps_after_other_events():
    s = loads_scenario("events: [{at: 0.5, unbalance: 1.0e-5}, {at: 1, speed: 400}]")
    assert s.length(300.0, 100.0) == pytest.approx(2.0)


def test_what_each_event_reports():
    rig = rig_with("{at: 0.0, fault: {type: outer, bearing: left, diameter: 2.5e-4}}, "
                   "{at: 0.0, grow: {fault: 0, to: 1.0e-3, over: 1}}")
    assert rig.scenario.apply(rig) == [
        "fault onset: outer 0.25 mm on the left bearing (fault0)",
        "growth of inner_right: 0.5 -> 1 mm over 1 s (linear)"]
    none = Rig(paper_config(fault__type="none"),
               scenario=loads_scenario("events: [{at: 0, clear: x}]"))
    with pytest.raises(ScenarioError, match=r"no fault named 'x' in the rig \(known: none\)"):
        none.step()


def test_file_errors_name_the_line_and_the_file(tmp_path):
    with pytest.raises(ScenarioError, match="malformed YAML at line 3"):
        loads_scenario("events:\n  - {at: 1, speed: 3}\n  - {at: 2 speed: 4}\n")
    from bearing_sim_ros.rig.scenario import load_scenario
    with pytest.raises(ScenarioError, match="cannot read scenario .*nope.yaml"):
        load_scenario(tmp_path / "nope.yaml")
