"""The rig node ``bearing_sim``: steps the session in real time and publishes it.

    ros2 run bearing_sim_ros bearing_sim_node --ros-args --params-file config/paper_jis6306.yaml

It streams from its first spin. For a node that a system configures and
activates in order, see :mod:`bearing_sim_ros.ros.managed`; both share
:class:`~bearing_sim_ros.ros.core.RigNodeCore`.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.node import Node

from ..rig.config import ConfigError, Config, from_flat
from ..physics.params import ParameterError
from .core import PUBLISHER_QOS, RigNodeCore, check_params_files
from .lifecycle import construct, finished, init, serve
from .parameters import declare_all

__all__ = ["BearingSimNode", "main", "PUBLISHER_QOS"]


class BearingSimNode(RigNodeCore, Node):
    """The virtual rig.

    Args:
        sinks: extra consumers of every block (recorder, rerun): objects with
            ``write(block, out_messages)`` and ``close()``. ``write`` runs on the
            pacing thread, so a slow sink delays blocks (the node's own recorder
            and rerun sink hand their work to writer threads). A sink that raises
            is closed and dropped with an error in the log; the rig keeps streaming.
        wall_clock: monotonic seconds, for pacing (tests may inject one).
        **kwargs: passed to ``rclpy.node.Node`` (context, parameter_overrides, ...).
    """

    def __init__(self, *, sinks=(), wall_clock=time.monotonic, **kwargs):
        Node.__init__(self, "bearing_sim", **kwargs)
        values = declare_all(self, Config().flat())
        self._init_core(sinks, wall_clock)
        self._build(from_flat(values))
        self._open_interfaces()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        # The thread starts at the executor's first spin, as a timer would have.
        self._begin_timer = self.create_timer(0.0, self._begin, clock=self._steady)
        if self.config.rig.record_path:
            self.start_recording(self.config.rig.record_path)
        if self.config.rig.rerun != "off":
            self.start_rerun(background=self.config.rig.rerun != "save")
        self._log_up()
        self._tune_process()


def main(args=None) -> int:
    """Console script ``bearing_sim_node``."""
    try:
        check_params_files(sys.argv if args is None else args)
    except (ParameterError, ConfigError) as exc:
        print(f"bearing_sim: error: {exc}", file=sys.stderr)
        return 2
    try:
        init("bearing_sim", args)
    except Exception as exc:  # noqa: BLE001 - e.g. a malformed --params-file
        print(f"bearing_sim: error: {exc}", file=sys.stderr)
        return 2
    try:
        node = construct(BearingSimNode)
    except (ParameterError, ConfigError, ValueError) as exc:
        print(f"bearing_sim: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    if node is None:                  # stopped while starting
        rclpy.try_shutdown()
        finished()
        return 0
    return serve(node)


if __name__ == "__main__":
    sys.exit(main())
