"""Every ROS parameter of the rig, declared in one place from the config schema.

Each parameter carries a description with its unit and allowed range
(``ros2 param describe``), a numeric range where both bounds exist, and
``read_only`` unless it may change while the rig runs.
"""

from __future__ import annotations

import difflib

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType)
from rclpy.parameter import Parameter

from ..rig.config import KNOWN_KEYS
from ..rig.frontend import RUNTIME_KEYS
from ..physics.params import ParameterError, allowed, check, coerce

__all__ = ["RUNTIME", "declare_all", "descriptor", "check_unknown_overrides"]

#: Parameters that may be set while the rig runs; all others are read-only.
RUNTIME = RUNTIME_KEYS

#: Parameters that rclpy or the ROS tooling declare themselves.
FOREIGN_PREFIXES = ("qos_overrides.", "use_sim_time", "start_type_description_service")

_TYPES = {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
          bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
          tuple: ParameterType.PARAMETER_STRING_ARRAY}


def descriptor(name: str, meta: dict) -> ParameterDescriptor:
    unit = f" [{meta['unit']}]" if meta["unit"] else ""
    d = ParameterDescriptor(
        name=name, type=_TYPES[meta["kind"]], description=f"{meta['doc']}{unit}",
        additional_constraints=allowed(meta), read_only=name not in RUNTIME)
    lo = meta["ge"] if meta["ge"] is not None else meta["gt"]
    hi = meta["le"] if meta["le"] is not None else meta["lt"]
    if lo is not None and hi is not None:
        if meta["kind"] is float:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
        elif meta["kind"] is int:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def check_unknown_overrides(names) -> None:
    """Raise ParameterError for a params-file key the rig does not know."""
    for name in names:
        if name in KNOWN_KEYS or name.startswith(FOREIGN_PREFIXES):
            continue
        close = difflib.get_close_matches(name, list(KNOWN_KEYS), n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ParameterError(f"unknown parameter {name!r}{hint}")


def declare_all(node, defaults: dict, errors: list | None = None) -> dict:
    """Declare every rig parameter on ``node``; returns name -> value (schema-coerced).

    Overrides from ``--params-file`` or ``-p`` are coerced through the schema
    first, so ``eccentricity: 0`` (an integer) works for a double parameter.

    Args:
        errors: if given, a bad override is appended to it (the message) and the
            default declared instead, rather than raised.

    Raises:
        ParameterError: an override has the wrong type or is out of range.
    """
    overrides = getattr(node, "_parameter_overrides", {})
    try:
        check_unknown_overrides(overrides)
    except ParameterError as exc:
        if errors is None:
            raise
        errors.append(str(exc))
    values = {}
    for name, meta in KNOWN_KEYS.items():
        value = defaults[name]
        if name in overrides:
            try:
                value = coerce(name, overrides[name].value, meta)
                check(name, value, meta)
            except ParameterError as exc:
                if errors is None:
                    raise
                errors.append(str(exc))
                value = defaults[name]
        if meta["kind"] is tuple:
            # rclpy infers an empty list as a byte array: declare by type when empty.
            value = list(value) if value else Parameter.Type.STRING_ARRAY
        param = node.declare_parameter(name, value, descriptor(name, meta),
                                       ignore_override=True)
        values[name] = coerce(name, () if param.value is None else param.value, meta)
    return values
