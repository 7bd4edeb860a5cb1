"""Room ``rig``: the rig session and its configuration.

``config`` (ROS-params YAML to a validated Config, ``--set`` overrides), ``params``
(the rig's own keys), ``yaml_text``, ``scenario`` (timed events), ``session``
(:class:`~bearing_sim_ros.rig.session.Session`: advance(n) gives a block of every
channel), and ``frontend`` (:class:`~bearing_sim_ros.rig.frontend.Rig`: a session
with its message stream and event log, the one code path the node, the CLI and
the datasets drive).

May import: ``physics``, ``dsp``, ``io`` (the message stream).
"""

_MOVED = {"Rig": "frontend", "replay": "frontend"}


def __getattr__(name):
    # ``bearing_sim_ros.rig`` was the module of Rig and replay in 0.1.
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(f"bearing_sim_ros.rig.{name} moved to bearing_sim_ros.rig.{_MOVED[name]}"
                      f" (or `from bearing_sim_ros import {name}`); the old path goes in 0.2",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(f"{__name__}.{_MOVED[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
