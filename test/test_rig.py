"""The rig: runtime changes become events at the sample they take effect, a replay
of those events is the same run, and each change reaches the part it drives.
"""

import json

import numpy as np
import pytest

from bearing_sim_ros.physics.params import ParameterError
from bearing_sim_ros.rig.frontend import RUNTIME_KEYS, Rig, replay
from bearing_sim_ros.rig.scenario import loads_scenario
from bearing_sim_ros.rig.session import SpeedCommandError

from conftest import paper_config


def drive(rig):
    """Three blocks, a speed command, two blocks, a config change, two blocks."""
    heard = []
    rig.listeners.append(heard.append)
    blocks = [rig.step()[0] for _ in range(3)]
    rig.set_speed(350.0)
    blocks += [rig.step()[0] for _ in range(2)]
    rig.apply(rig.candidate({"fault.diameter": 7e-4, "rotor.eccentricity": 2e-5,
                             "real_time_factor": 2.0, "sensor.noise_stddev": 0.3}))
    blocks += [rig.step()[0] for _ in range(2)]
    return blocks, heard


def test_runtime_changes_are_events_stamped_where_they_take_effect():
    rig = Rig(paper_config())
    _, heard = drive(rig)
    assert [e["kind"] for e in rig.events] == ["speed", "config"]
    speed, config = rig.events
    assert (speed["sample"], speed["value"]) == ("2880", "350.0")
    assert float(speed["time"]) == pytest.approx(0.06)
    assert config["sample"] == "4800"
    # Only what changes the data is recorded; the pacing is not.
    assert json.loads(config["changes"]) == {"fault.diameter": 7e-4,
                                             "rotor.eccentricity": 2e-5,
                                             "sensor.noise_stddev": 0.3}
    # The recorded text is the same whatever order the keys were set in.
    assert config["changes"] == '{"fault.diameter": 0.0007, "rotor.eccentricity": 2e-05, ' \
        '"sensor.noise_stddev": 0.3}'

    assert heard == rig.events


def test_replaying_the_events_is_the_same_run():
    original = Rig(paper_config(sensor__noise_stddev=0.1, sensor__seed=4))
    blocks, _ = drive(original)
    again = Rig(paper_config(sensor__noise_stddev=0.1, sensor__seed=4))
    replayed = []
    replay(again, original.events, len(blocks), on_block=lambda b, m: replayed.append(b))
    for a, b in zip(blocks, replayed):
        for name in ("right/accel", "left/displacement", "shaft/speed"):
            assert np.array_equal(a[name], b[name]), name
    assert again.events == original.events
    assert len(replayed) == len(blocks)


def test_each_change_reaches_what_it_drives():
    rig = Rig(paper_config(imu_rate=200.0))
    rig.step()                                      # the stream exists from here on
    changed = rig.apply(rig.candidate({
        "fault.type": "outer", "rotor.eccentricity": 3e-5, "speed.max_acceleration": 50.0,
        "sensor.bias_mean": 0.25, "imu_rate": 100.0}))
    # An outer fault without its own angle goes to the middle of the load zone.
    assert set(changed) == {"fault.type", "fault.start_angle", "rotor.eccentricity",
                            "speed.max_acceleration", "sensor.bias_mean", "imu_rate"}
    s = rig.session
    assert [f.defect.kind for f in s.faults] == ["outer"]
    assert s.model.params[6] == 3e-5
    assert s.ramp.max_acceleration == 50.0
    assert s._accel.params.bias_mean == 0.25
    assert rig.stream.imu_rate == 100.0
    block = rig.step()[0]
    assert np.mean(block["right/accel"] - block["right/accel_true"]) == pytest.approx(0.25)


def test_fixed_keys_cannot_change_while_running_and_nothing_changes_then():
    rig = Rig(paper_config())
    before = rig.config
    with pytest.raises(ValueError, match="cannot change bearing.ball_count, sampling.rate "
                                         "while the rig runs"):
        rig.apply(rig.candidate({"bearing.ball_count": 9, "sampling.rate": 96000}))
    assert rig.config is before and rig.events == []
    assert not {"bearing.ball_count", "sampling.rate"} & RUNTIME_KEYS
    with pytest.raises(ParameterError, match="fault.diameter = -1.0"):
        rig.candidate({"fault.diameter": -1.0})


def test_a_refused_speed_command_is_not_an_event():
    rig = Rig(paper_config())
    with pytest.raises(SpeedCommandError):
        rig.set_speed(-5.0)
    assert rig.events == []


def test_replayed_events_of_each_kind():
    rig = Rig(paper_config())
    rig.apply_event({"sample": "0", "time": "0.0", "kind": "speed", "value": "120.0"})
    assert rig.session.ramp.target == 120.0
    rig.apply_event({"sample": "0", "time": "0.0", "kind": "config",
                     "changes": json.dumps({"fault.diameter": 3e-4})})
    assert rig.session.faults[0].defect.diameter == 3e-4
    rig.apply_event({"sample": "0", "time": "0.0", "kind": "scenario", "text": "anything"})
    assert [e["kind"] for e in rig.events] == ["speed", "config"]
    with pytest.raises(ValueError, match="unknown event kind 'teleport'"):
        rig.apply_event({"sample": "0", "kind": "teleport"})


def test_scenario_lines_go_to_the_listeners_but_not_into_the_log():
    rig = Rig(paper_config(), scenario=loads_scenario("events: [{at: 0.04, speed: 310}]"))
    heard = []
    rig.listeners.append(heard.append)
    for _ in range(3):
        rig.step()
    assert rig.events == []
    assert [(e["kind"], e["sample"], e["text"]) for e in heard] == [
        ("scenario", "1920", "speed set-point 310 rad/s")]


def test_blocks_without_messages_build_no_stream():
    rig = Rig(paper_config())
    block, messages = rig.step(messages=False)
    assert messages == [] and rig._stream is None and block.n == 960
    block, messages = Rig(paper_config()).step(480)
    assert block.n == 480 and {m.topic for m in messages} >= {"right/accel", "ground_truth"}


def test_changes_before_the_first_block_reach_the_stream_made_later():
    rig = Rig(paper_config(imu_rate=200.0))
    rig.apply(rig.candidate({"imu_rate": 50.0, "sensor.noise_stddev": 0.2}))
    assert rig._stream is None
    assert rig.stream.imu_rate == 50.0


def test_a_rig_read_block_by_block_never_loads_the_message_stream():
    """``simulate --out`` and the dataset workers step the rig without messages: the
    message stream (and what it imports) is loaded at its first use only, so their
    start-up does not pay for it. In a fresh process, since this one has it loaded."""
    import pathlib
    import subprocess
    import sys

    code = ("import sys\n"
            "from conftest import paper_config\n"
            "from bearing_sim_ros.rig.frontend import Rig\n"
            "rig = Rig(paper_config())\n"
            "block, messages = rig.step(messages=False)\n"
            "print(messages, 'bearing_sim_ros.io.messages' in sys.modules)\n"
            "rig.step()\n"
            "print('bearing_sim_ros.io.messages' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(pathlib.Path(__file__).parent))
    assert out.stdout.split() == ["[]", "False", "True"], out.stderr
