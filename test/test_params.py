"""Parameter groups: how raw YAML/CLI/ROS values are read, and the relations between keys.

The edges a user meets: booleans written as words, lists of defect strings,
balls that just touch on the pitch circle, a start speed equal to the limit,
block sizes that are almost whole, DAQ bits without a range, and validated
groups that cannot be changed afterwards.
"""

import dataclasses
import math
import re

import pytest

from bearing_sim_ros.rig.config import Config
from bearing_sim_ros.physics.params import (BearingParams, FaultParams, ParameterError,
                                            RotorParams, SamplingParams, SensorParams,
                                            SpeedParams)


@pytest.mark.parametrize("text,value", [("true", True), ("True", True), ("FALSE", False),
                                        ("false", False), (True, True), (False, False)])
def test_booleans_read_from_words_in_any_case(text, value):
    assert Config().with_overrides({"publish_clock": text}).rig.publish_clock is value


@pytest.mark.parametrize("text", ["yes", "1", 1, 0.0, "", None])
def test_anything_else_is_not_a_boolean(text):
    with pytest.raises(ParameterError, match=re.escape(f"publish_clock = {text!r}: expected bool")):
        Config().with_overrides({"publish_clock": text})


def test_numbers_read_from_text_and_whole_floats_as_counts():
    cfg = Config().with_overrides({"rotor.disk_mass": "30.5", "bearing.ball_count": 9.0,
                                   "sensor.seed": "12"})
    assert cfg.rotor.disk_mass == 30.5 and cfg.bearing.ball_count == 9
    assert isinstance(cfg.bearing.ball_count, int) and cfg.sensor.seed == 12
    for key, value in (("bearing.ball_count", "nine"), ("rotor.disk_mass", [1.0]),
                       ("rotor.disk_mass", True), ("fault.type", 3)):
        with pytest.raises(ParameterError, match=re.escape(f"{key} = {value!r}: expected")):
            Config().with_overrides({key: value})


def test_additional_defects_from_a_list_or_one_string():
    listed = FaultParams(additional=["inner left 1e-4", " outer right 2e-4 "])
    assert listed.additional == ("inner left 1e-4", "outer right 2e-4")
    joined = FaultParams(additional="inner left 1e-4; outer right 2e-4;")
    assert joined.additional == listed.additional
    with pytest.raises(ParameterError, match=r"fault.additional = \['inner left 1e-4', 5\]: "
                                             "expected tuple"):
        FaultParams(additional=["inner left 1e-4", 5])
    with pytest.raises(ParameterError, match="fault.additional = 5: expected tuple"):
        FaultParams(additional=5)
    with pytest.raises(ParameterError, match="fault.additional entry 'inner left'"):
        FaultParams(additional=["inner left"])


def test_balls_that_just_touch_fit_and_one_more_does_not():
    D, n = 0.052, 8
    touching = D * math.sin(math.pi / n)            # neighbours' centres one d apart
    BearingParams(pitch_diameter=D, ball_count=n, ball_diameter=touching)
    with pytest.raises(ParameterError, match=f"bearing.ball_count = {n}: {n} balls of .* "
                                             "do not fit .* at most 7"):
        BearingParams(pitch_diameter=D, ball_count=n, ball_diameter=touching * 1.001)
    with pytest.raises(ParameterError, match="bearing.ball_diameter = 0.052: must be < "
                                             "bearing.pitch_diameter"):
        BearingParams(pitch_diameter=0.052, ball_diameter=0.052, ball_count=3)


def test_the_start_speed_may_equal_the_limit_but_not_pass_it():
    assert SpeedParams(initial=1000.0, max=1000.0).initial == 1000.0
    with pytest.raises(ParameterError, match="speed.initial = 1000.5: must be <= speed.max"):
        SpeedParams(initial=1000.5, max=1000.0)


@pytest.mark.parametrize("rate,block_rate,size", [(48000, 50.0, 960), (48000, 1000.0, 48),
                                                  (44100, 1.0, 44100), (48000, 48000 / 7, 7)])
def test_blocks_hold_a_whole_number_of_samples(rate, block_rate, size):
    if block_rate > 1000:
        with pytest.raises(ParameterError, match="sampling.block_rate"):
            SamplingParams(rate=rate, block_rate=block_rate)
        return
    assert SamplingParams(rate=rate, block_rate=block_rate).block_size == size


@pytest.mark.parametrize("block_rate", [70.0, 49.99, 50.0001])
def test_a_block_rate_that_leaves_a_fraction_of_a_sample_is_refused(block_rate):
    with pytest.raises(ParameterError, match=f"sampling.block_rate = {block_rate!r}: must "
                                             "divide sampling.rate = 48000 Hz"):
        SamplingParams(rate=48000, block_rate=block_rate)


def test_a_block_rate_off_by_rounding_only_is_accepted():
    assert SamplingParams(rate=48000, block_rate=48000 / 960 * (1 + 1e-13)).block_size == 960


def test_daq_bits_need_a_range_and_a_range_needs_no_bits():
    with pytest.raises(ParameterError, match="sensor.daq_bits = 12: needs sensor.daq_range"):
        SensorParams(daq_bits=12)
    assert SensorParams(daq_range=50.0).daq_bits == 0
    assert SensorParams(daq_range=50.0, daq_bits=12).daq_bits == 12


@pytest.mark.parametrize("group", [RotorParams(), BearingParams(), FaultParams(),
                                   SpeedParams(), SamplingParams(), SensorParams()])
def test_a_validated_group_cannot_be_changed_behind_the_checks(group):
    name = dataclasses.fields(group)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(group, name, getattr(group, name))
    changed = group.replace(**{name: getattr(group, name)})
    assert changed == group and hash(changed) == hash(group)
