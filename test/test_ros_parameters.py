"""The rig's ROS parameters as declared (ros/parameters.py): each descriptor from the config
schema, the check of unknown overrides, and declare_all's coercion and error handling, on
a stand-in node (nothing here needs a ROS context)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from bearing_sim_ros.rig.config import KNOWN_KEYS, Config
from bearing_sim_ros.physics.params import ParameterError, allowed
from bearing_sim_ros.ros import parameters

TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
         bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
         tuple: ParameterType.PARAMETER_STRING_ARRAY}


@pytest.mark.parametrize("name", sorted(KNOWN_KEYS))
def test_each_descriptor_says_what_the_schema_says(name):
    meta = KNOWN_KEYS[name]
    d = parameters.descriptor(name, meta)
    assert d.name == name and d.type == TYPES[meta["kind"]]
    unit = f" [{meta['unit']}]" if meta["unit"] else ""
    assert d.description == meta["doc"] + unit
    assert d.additional_constraints == allowed(meta)
    assert d.read_only is (name not in parameters.RUNTIME)
    lo = meta["ge"] if meta["ge"] is not None else meta["gt"]
    hi = meta["le"] if meta["le"] is not None else meta["lt"]
    ranged = lo is not None and hi is not None
    if ranged and meta["kind"] is float:
        (r,) = d.floating_point_range
        assert (r.from_value, r.to_value, r.step) == (float(lo), float(hi), 0.0)
        assert list(d.integer_range) == []
    elif ranged and meta["kind"] is int:
        (r,) = d.integer_range
        assert (r.from_value, r.to_value, r.step) == (int(lo), int(hi), 1)
        assert list(d.floating_point_range) == []
    else:
        assert list(d.floating_point_range) == [] == list(d.integer_range)


def test_the_ranges_cover_both_kinds_of_bound():
    """The cases above all occur among the keys: a float range from an exclusive lower
    bound (gt) and from an inclusive one (ge), an integer range, and a float key with
    one bound only (no range)."""
    seen = set()
    for name, meta in KNOWN_KEYS.items():
        d = parameters.descriptor(name, meta)
        lower = meta["ge"] is not None or meta["gt"] is not None
        upper = meta["le"] is not None or meta["lt"] is not None
        if d.floating_point_range:
            seen.add("float from gt" if meta["ge"] is None else "float from ge")
        if d.integer_range:
            seen.add("int")
        if meta["kind"] is float and lower != upper:
            assert not d.floating_point_range
            seen.add("one bound")
    assert seen == {"float from gt", "float from ge", "int", "one bound"}
    assert parameters.descriptor("fault.diameter", KNOWN_KEYS["fault.diameter"]).read_only \
        is False
    assert parameters.descriptor("rotor.disk_mass", KNOWN_KEYS["rotor.disk_mass"]).read_only


def test_unknown_overrides_are_refused_with_the_nearest_key():
    parameters.check_unknown_overrides(["fault.diameter", "qos_overrides./x.depth",
                                        "use_sim_time", "start_type_description_service"])
    with pytest.raises(ParameterError, match=r"^unknown parameter 'rotor.disk_mas'; did you "
                                             r"mean 'rotor.disk_mass'\?$"):
        parameters.check_unknown_overrides(["fault.diameter", "rotor.disk_mas"])
    with pytest.raises(ParameterError, match=r"^unknown parameter 'zzzz'$"):
        parameters.check_unknown_overrides(["zzzz"])


class StandIn:
    """What declare_all uses of a node: its overrides and declare_parameter."""

    def __init__(self, **overrides):
        self._parameter_overrides = {k: SimpleNamespace(value=v) for k, v in overrides.items()}
        self.declared = {}

    def declare_parameter(self, name, value, descriptor, ignore_override):
        assert ignore_override is True and descriptor.name == name
        self.declared[name] = value
        return SimpleNamespace(value=None if isinstance(value, Parameter.Type) else value)


def test_declare_all_declares_every_key_with_overrides_coerced():
    defaults = Config().flat()
    node = StandIn(**{"rotor.eccentricity": 0, "speed.initial": 250, "fault.type": "ball"})
    values = parameters.declare_all(node, defaults)
    assert list(node.declared) == list(KNOWN_KEYS)
    assert values["rotor.eccentricity"] == 0.0 and type(values["rotor.eccentricity"]) is float
    assert values["speed.initial"] == 250.0 and values["fault.type"] == "ball"
    assert node.declared["fault.additional"] is Parameter.Type.STRING_ARRAY     # empty list
    assert values["fault.additional"] == ()
    untouched = {k: v for k, v in values.items()
                 if k not in ("rotor.eccentricity", "speed.initial", "fault.type")}
    assert untouched == {k: v for k, v in defaults.items() if k in untouched}


def test_a_bad_override_raises_or_with_an_error_list_is_noted_and_the_default_declared():
    defaults = Config().flat()
    with pytest.raises(ParameterError, match="bearing.clearance = -3e-05: must be >= -2e-05"):
        parameters.declare_all(StandIn(**{"bearing.clearance": -3e-5}), defaults)
    with pytest.raises(ParameterError, match="unknown parameter 'rotor.disk_mas'"):
        parameters.declare_all(StandIn(**{"rotor.disk_mas": 3.0}), defaults)
    errors = []
    node = StandIn(**{"bearing.clearance": -3e-5, "rotor.disk_mas": 3.0,
                      "speed.initial": 300.0})
    values = parameters.declare_all(node, defaults, errors)
    assert len(errors) == 2
    assert errors[0].startswith("unknown parameter 'rotor.disk_mas'")
    assert errors[1].startswith("bearing.clearance = -3e-05")
    assert values["bearing.clearance"] == defaults["bearing.clearance"]
    assert values["speed.initial"] == 300.0             # the good override still applies
    assert len(node.declared) == len(KNOWN_KEYS)
