"""The managed (lifecycle) rig node ``bearing_sim``, for systems that bring drivers up in order.

    ros2 run bearing_sim_ros bearing_sim_lifecycle_node --ros-args --params-file config/paper_jis6306.yaml
    ros2 lifecycle set /bearing_sim configure
    ros2 lifecycle set /bearing_sim activate

The same rig as :class:`~bearing_sim_ros.ros.node.BearingSimNode` (they share
:class:`~bearing_sim_ros.ros.core.RigNodeCore`), driven through the standard
``lifecycle_msgs`` services:

- ``configure``: read the parameters, check the config, build the rig and
  compile its kernel; open the publishers, the speed command, ``/diagnostics``
  and ``/tf_static``. A bad config fails the transition (back to
  ``unconfigured``) and logs the one-line reason, also kept in
  :attr:`BearingSimLifecycleNode.configure_error`.
- ``activate``: stream from the current state. A ``record_path`` starts a
  recording (the second activation records to ``<record_path>_2``, and so on:
  recordings are never overwritten). A rerun dashboard opens.
- ``deactivate``: stop streaming between two blocks and keep the state;
  finalise the recording. The next ``activate`` goes on from the same sample,
  so ``seq`` and ``t0`` continue with no gap and no jump; the pacing is
  re-anchored, so there is no burst to catch up the time spent inactive.
- ``cleanup``: close every sink and interface and drop the rig (back to
  ``unconfigured``; the next configure reads the parameters again).
- ``shutdown``: the same, from any state.

While unconfigured only the runtime parameters (``ros2 param describe``) can be
set, as on the plain node; the rest come from the params file or ``-p``.
"""

from __future__ import annotations

import sys
import time

import rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from ..rig.config import Config, ConfigError, from_flat
from ..physics.params import ParameterError
from .core import PUBLISHER_QOS, RigNodeCore, check_params_files
from .lifecycle import construct, finished, init, serve
from .parameters import declare_all

__all__ = ["BearingSimLifecycleNode", "main"]


class BearingSimLifecycleNode(RigNodeCore, LifecycleNode):
    """The virtual rig as a managed node (node name ``bearing_sim``).

    Args:
        sinks, wall_clock: as for :class:`~bearing_sim_ros.ros.node.BearingSimNode`.
        config_error: a problem found before the node existed (a params file that
            does not load); ``configure`` fails with it.
        **kwargs: passed to ``rclpy.lifecycle.LifecycleNode``.
    """

    def __init__(self, *, sinks=(), wall_clock=time.monotonic, config_error: str = "",
                 **kwargs):
        LifecycleNode.__init__(self, "bearing_sim", **kwargs)
        self._init_core(sinks, wall_clock)
        self.configure_error = config_error
        self.activations = 0
        # A bad override is declared with its default, so the node exists and answers its
        # services; configure refuses with the reason.
        errors: list[str] = []
        declare_all(self, Config().flat(), errors)
        self.configure_error = self.configure_error or (errors[0] if errors else "")
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.get_logger().info("unconfigured; configure, then activate, to stream")

    def _make_publisher(self, kind, topic, qos=None):
        return self.create_lifecycle_publisher(kind, topic, qos or PUBLISHER_QOS,
                                               **self._publisher_options())

    # -- transitions --------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            if self.configure_error:
                raise ConfigError(self.configure_error)
            self._build(from_flat(self.parameter_values()))
        except Exception as exc:  # noqa: BLE001 - any reason fails the transition, named
            self.configure_error = str(exc).splitlines()[0] if str(exc) else repr(exc)
            self.get_logger().error(f"configure failed: {self.configure_error}")
            self.rig = None
            return TransitionCallbackReturn.FAILURE
        self.configure_error = ""
        self.streaming_state = "inactive"
        self._open_interfaces()
        self._log_up()
        self._tune_process()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)       # enables the managed publishers
        if result != TransitionCallbackReturn.SUCCESS:
            return result
        with self._lock:
            self.activations += 1
            path = self.config.rig.record_path
            if path:
                self.start_recording(path if self.activations == 1
                                     else f"{path}_{self.activations}")
            if self.config.rig.rerun != "off" and self.viewer is None:
                self.start_rerun(background=self.config.rig.rerun != "save")
            self._anchor_wall = None          # pacing starts from now: no catch-up burst
            self.integrator_error = ""
            self._start_pacing()
            self.streaming_state = "on"
        self.get_logger().info(f"active: streaming from t = {self.session.time:.3f} s "
                               f"(block {self.session.seq})")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_pacing()                   # returns between two blocks
        self.streaming_state = "inactive"
        self.stop_recording()
        self.get_logger().info(f"inactive: stopped at t = {self.session.time:.3f} s "
                               f"(next block {self.session.seq}); the state is kept")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.get_logger().error(f"error in state {state.label}: releasing the rig")
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _release(self) -> None:
        """Stop streaming, close every sink, drop interfaces and the rig."""
        if self.rig is None:
            return
        self.close()
        self._close_interfaces()
        self.rig = None
        self.activations = 0

    @property
    def config(self) -> Config:
        if self.rig is None:
            raise RuntimeError("the lifecycle rig is not configured")
        return self.rig.config

    def close(self) -> None:
        if self.rig is not None:
            super().close()
        else:
            self._stop_pacing()


def main(args=None) -> int:
    """Console script ``bearing_sim_lifecycle_node``: starts unconfigured and waits."""
    argv = sys.argv if args is None else args
    problem = ""
    try:
        check_params_files(argv)
    except (ParameterError, ConfigError) as exc:
        problem = str(exc)          # configure fails with it; the node still comes up
    try:
        init("bearing_sim", args)
    except Exception as exc:  # noqa: BLE001 - e.g. a malformed --params-file
        print(f"bearing_sim: error: {problem or exc}", file=sys.stderr)
        return 2
    node = construct(BearingSimLifecycleNode, config_error=problem)
    if node is None:                  # stopped while starting
        rclpy.try_shutdown()
        finished()
        return 0
    return serve(node)


if __name__ == "__main__":
    sys.exit(main())
