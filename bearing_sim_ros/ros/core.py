"""What both rig nodes share: pacing, publishing, commands, parameters, sinks, diagnostics.

A pacing thread advances the simulation to match wall time x
``real_time_factor``: it sleeps until the next block is due, steps it and
publishes it, so the executor only wakes for commands, parameters and the 1 Hz
diagnostics. Every block goes out on the full-rate topics, the decimated Imu,
the joint state and (when it changes) the ground truth. Falling behind is
reported on ``/diagnostics`` and in the log, never hidden.
"""

from __future__ import annotations

import collections
import gc
import os
import sys
import threading
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray

from ..rig.config import Config, KNOWN_KEYS, from_flat
from ..io import messages
from ..io.recorder import RecorderError, RecordingSink, path_under_root
from ..io.rerun_sink import RerunError
from ..physics.params import ParameterError
from ..rig.frontend import Rig
from ..rig.session import IntegratorError, SpeedCommandError
from .convert import MSG_CLASSES
from .dashboard import Dashboard
from .diagnostics import Diagnostics
from .lifecycle import context_down
from .pacing import Pacing, _between_blocks
from .sinks import SINK_BATCH, Sinks

__all__ = ["RigNodeCore", "PUBLISHER_QOS", "check_params_files"]

PUBLISHER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST, depth=10)

LATENCY_WINDOW = 3000  # blocks kept for latency percentiles
SWITCH_INTERVAL = 5e-4  # s, the most the pacing thread waits for the GIL at a hand-over


class RigNodeCore(Pacing, Sinks, Diagnostics):
    """What the plain node and the lifecycle node share: everything but the start-up order.

    Mixed into ``rclpy.node.Node`` (:class:`~bearing_sim_ros.ros.node.BearingSimNode`)
    or ``rclpy.lifecycle.LifecycleNode``
    (:class:`~bearing_sim_ros.ros.managed.BearingSimLifecycleNode`). The plain node
    builds and streams in its constructor; the lifecycle node does the same steps
    in its transitions:

    - ``_init_core``: counters, lock and events; no rig yet;
    - ``_build(config)``: the rig, its session warmed up (the kernel compiled);
    - ``_open_interfaces()``: publishers, the speed command, the diagnostics timer;
    - ``_start_pacing()`` / ``_stop_pacing()``: the pacing thread, which streams;
    - ``_close_interfaces()``: the reverse of ``_open_interfaces``.
    """

    rig: Rig | None = None

    def _init_core(self, sinks=(), wall_clock=time.monotonic) -> None:
        self.sinks = list(sinks)
        self._wall = wall_clock
        self.recording: RecordingSink | None = None
        self.recording_error = ""
        self.dashboard = Dashboard(self._say, batch=SINK_BATCH)
        self._pubs = {}
        self._speed_sub = None
        self._diag_timer = None
        self._begin_timer = None
        self.tf_static_error = ""
        self.streaming_state = "on"       # the lifecycle node: "inactive" between activations
        # Counters reported on /diagnostics.
        self.blocks_published = 0
        self.dropped = 0
        self.overruns = 0
        self.re_anchors = 0
        self.rejected_commands = 0
        self.integrator_error = ""
        self._latency = collections.deque(maxlen=LATENCY_WINDOW)
        self._window = (self._wall(), 0.0)
        self._behind_logged = 0.0
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        # The pacing thread steps and publishes; executor callbacks (commands, parameters,
        # diagnostics) change or read the rig under the same lock, between blocks.
        self._lock = threading.RLock()
        self._wake = threading.Event()      # set: look at the pacing again now
        self._halt = threading.Event()
        self._pacer: threading.Thread | None = None
        self._anchor_wall = None      # set at the first tick: spinning may start much later
        self._anchor_sample = 0

    def _build(self, config: Config) -> None:
        """Make the rig for ``config`` and compile its kernel (ParameterError, ScenarioError)."""
        scenario = None
        if config.rig.scenario:
            from ..rig.scenario import load_scenario
            scenario = load_scenario(config.rig.scenario)     # ScenarioError stops start-up
        rig = Rig(config, hardware_id=self.get_fully_qualified_name(), scenario=scenario)
        compile_time = rig.warm_up()
        if compile_time > 1.0:
            self.get_logger().info(f"compiled the kernel and the sensor chain in "
                                   f"{compile_time:.1f} s (cached for later starts)")
        self.rig = rig
        self.session = rig.session
        self.rig.listeners.append(self._on_rig_event)
        # Runtime record paths and rerun save targets stay under this (read-only) directory.
        self.record_root = Path(config.rig.record_root or os.getcwd()).resolve()
        self._window = (self._wall(), self.session.time)

    @staticmethod
    def _publisher_options() -> dict:
        """Every rig publisher's options: the standard QoS overrides, no event handlers.

        No QoS event handlers: each one is a waitable that rclpy adds to the wait set
        on every spin, which made the executor the node's largest cost. A subscriber
        with incompatible QoS still warns on its own side.
        """
        return {"qos_overriding_options": QoSOverridingOptions.with_default_policies(),
                "event_callbacks": PublisherEventCallbacks(use_default_callbacks=False)}

    def _make_publisher(self, kind, topic, qos=None):
        """A publisher (the lifecycle node makes its data publishers managed ones)."""
        return self.create_publisher(kind, topic, qos or PUBLISHER_QOS,
                                     **self._publisher_options())

    def _open_interfaces(self) -> None:
        """Publishers, the speed command subscription and the 1 Hz diagnostics."""
        self._pubs = {topic: self._make_publisher(MSG_CLASSES[kind], f"~/{topic}")
                      for topic, kind in messages.TOPICS.items()}
        self._pubs["markers"] = self._make_publisher(MarkerArray, "~/markers")
        self._pubs["/diagnostics"] = Node.create_publisher(      # unmanaged: always reports
            self, DiagnosticArray, "/diagnostics", PUBLISHER_QOS, **self._publisher_options())
        if self.config.rig.publish_clock:
            self._pubs["/clock"] = self._make_publisher(ClockMsg, "/clock")
        self._publish_tf_static()
        self._speed_sub = self.create_subscription(Float64, "~/speed_cmd", self._on_speed_cmd,
                                                   PUBLISHER_QOS)
        self._diag_timer = self.create_timer(1.0, self.publish_diagnostics, clock=self._steady)

    def _publish_tf_static(self) -> None:
        """The frames on /tf_static, latched (transient local), where tf2_msgs is installed."""
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.tf_static_error = ("tf2_msgs is not installed (the PyPI ROS wheels lack it): "
                                    "/tf_static is not published live; recordings still "
                                    "carry it")
            self.get_logger().info(self.tf_static_error)
            return
        from ..io.scene import tf_static
        latched = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST, depth=1,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = Node.create_publisher(self, TFMessage, "/tf_static", latched)
        pub.publish(tf_static(self.config, self.session.time).cdr)
        self._pubs["/tf_static"] = pub

    def _close_interfaces(self) -> None:
        for topic, pub in list(self._pubs.items()):
            destroy = getattr(self, "destroy_lifecycle_publisher", None)
            if destroy is not None and topic not in ("/diagnostics", "/tf_static"):
                destroy(pub)
            else:
                self.destroy_publisher(pub)
        self._pubs = {}
        if self._speed_sub is not None:
            self.destroy_subscription(self._speed_sub)
            self._speed_sub = None
        for timer in (self._diag_timer, self._begin_timer):
            if timer is not None:
                self.destroy_timer(timer)
        self._diag_timer = self._begin_timer = None

    def _tune_process(self) -> None:
        """After start-up: freeze the long-lived objects and shorten the GIL hand-over."""
        # Start-up leaves some 190 000 objects (rclpy, numpy, numba) that live as long as
        # the node; a full collection walking them takes 0.1 s on the pacing thread (five
        # blocks late), about once a minute. Frozen, collections only walk newer objects.
        gc.collect()
        gc.freeze()
        # The writer threads run Python too; when the pacing thread wakes it waits for the
        # GIL up to the switch interval (5 ms by default) at every hand-over, several per
        # block. 0.5 ms keeps a block's hand-overs well inside its period.
        sys.setswitchinterval(min(sys.getswitchinterval(), SWITCH_INTERVAL))

    def _log_up(self) -> None:
        c = self.config
        fault = ", ".join(f"{f.defect.kind} {f.defect.diameter * 1e3:g} mm on {f.defect.bearing}"
                          for f in self.session.faults) or "healthy"
        self.get_logger().info(
            f"rig up: {c.speed.initial:g} rad/s, {fault}; {c.sampling.rate} Hz in blocks of "
            f"{c.sampling.block_size} at {c.sampling.block_rate:g} Hz, real_time_factor "
            f"{c.rig.real_time_factor:g}; topics under {self.get_fully_qualified_name()}/")
        self._warn_unloaded()

    # -- pacing -------------------------------------------------------------------------

    @property
    def config(self) -> Config:
        return self.rig.config

    @property
    def real_time_factor(self) -> float:
        return self.config.rig.real_time_factor


    def _say(self, level: str, text: str) -> None:
        """Log through ROS while the context lives, to stderr after shutdown.

        One call line per level: rclpy remembers the severity of each calling line
        and raises ValueError if that line logs at another one later (a dashboard
        that failed, then one that opened, would have killed the pacing thread).
        """
        if self.context.ok():
            log = self.get_logger()
            if level == "info":
                log.info(text)
            elif level == "warning":
                log.warning(text)
            else:
                log.error(text)
        else:
            print(f"[{level.upper()}] [bearing_sim]: {text}", file=sys.stderr)







    def step(self):
        """Advance one block and hand it to every publisher and sink; returns the block."""
        if self.dashboard.pending:
            sink = self.dashboard.adopt()
            if sink is not None:
                self.sinks.append(sink)
        try:
            self.rig.before_block()
        except ParameterError as exc:          # a scenario event that cannot apply
            self.get_logger().error(f"{exc}; event skipped")
        try:
            block = self.session.advance()
        except IntegratorError as exc:
            # The session restored the state of the block start: nothing is lost and the
            # stream stays contiguous if a change lets the rig go on.
            self.integrator_error = str(exc)
            self.get_logger().error(f"{exc}; streaming stopped at t = {self.session.time:.3f} s"
                                    "; a parameter change or speed command retries the block")
            return None
        try:
            truth = self.session.ground_truth()
            out = self.rig.stream.block_messages(block, truth, dropped=self.dropped)
        except Exception:
            self.dropped += 1     # simulated, never published: the next preamble counts it
            raise
        failed = down = False
        for msg in out:
            # Shutting down mid-block: nothing more goes out live, and nothing to report;
            # the recording still gets the block, since some of it may have gone out.
            if not self.context.ok():
                down = True
                break
            pub = self._pubs.get(msg.topic)
            if pub is None:
                continue
            try:
                pub.publish(msg.cdr)        # serialized once, shared with the recorder
            except Exception as exc:  # noqa: BLE001 - a failed publish must not stop the rig
                if context_down(self):      # it went down since the check above: no error
                    self.get_logger().debug(f"publishing {msg.topic}: shutting down")
                    down = True
                    break
                failed = True
                self.get_logger().error(f"publishing {msg.topic} failed: {exc}")
        if failed:
            self.dropped += 1
        for sink in list(self.sinks):
            try:
                if hasattr(sink, "set_truth"):
                    sink.set_truth(truth)
                sink.write(block, out)
            except Exception as exc:  # noqa: BLE001
                if sink is self.viewer:     # the dashboard is a view: losing it is no error
                    self.get_logger().warning(f"rerun {self.dashboard.mode} stopped: {exc}; "
                                              "the rig keeps streaming without it")
                else:
                    self.get_logger().error(f"{type(sink).__name__} failed and was closed: "
                                            f"{exc}; the rig keeps streaming")
                self.sinks.remove(sink)
                if sink is self.recording:
                    self.recording = None
                    self.recording_error = str(exc)
                if sink is self.viewer:
                    self.dashboard.failed(exc)
                try:
                    sink.close()
                except Exception:  # noqa: BLE001
                    pass
        if down:
            return None
        self.blocks_published += 1
        if self.real_time_factor > 0:
            late = self._wall() - self._due_wall(block.start + block.n)
            self._latency.append(late)
            if late > 1.0 / self.config.sampling.block_rate:
                self.overruns += 1
        return block

    # -- commands -----------------------------------------------------------------------

    def _on_rig_event(self, event: dict) -> None:
        if event["kind"] == "scenario":
            self.get_logger().info(f"scenario, t = {float(event['time']):.3f} s: "
                                   f"{event['text']}")
        for sink in self.sinks:
            handler = getattr(sink, "on_event", None)
            if handler is not None:
                try:
                    handler(event)
                except Exception as exc:  # noqa: BLE001
                    self.get_logger().error(f"{type(sink).__name__} could not log an event: {exc}")

    @_between_blocks
    def _on_speed_cmd(self, msg: Float64) -> None:
        try:
            self.rig.set_speed(msg.data)
        except SpeedCommandError as exc:
            self.rejected_commands += 1
            self.get_logger().warning(f"rejected: {exc}")
            return
        s = self.session
        self.get_logger().info(f"speed command {msg.data:g} rad/s: ramping from "
                               f"{s.speed:.2f} rad/s, {s.ramp.time_to_target(s.sample):.2f} s")
        self._resume("a speed command")

    def _resume(self, why: str) -> None:
        """After a divergence, retry the restored block now that ``why`` changed the rig."""
        if not self.integrator_error:
            return
        self.integrator_error = ""
        self._anchor()              # no catch-up burst for the time spent stopped
        self._wake.set()
        self.get_logger().info(f"{why} after the divergence: streaming resumes from the restored "
                               f"state at t = {self.session.time:.3f} s")

    def _candidate(self, params) -> Config:
        changes = {p.name: (() if p.value is None else p.value)
                   for p in params if p.name in KNOWN_KEYS}
        if self.rig is None:        # not configured: check against the declared values
            return from_flat({**self.parameter_values(), **changes})
        return self.rig.candidate(changes)

    def parameter_values(self) -> dict:
        """Every rig parameter's current ROS value, by dotted key (schema-coerced)."""
        from rclpy.exceptions import ParameterUninitializedException

        from ..physics.params import coerce
        out = {}
        for name, meta in KNOWN_KEYS.items():
            try:
                value = self.get_parameter(name).value
            except ParameterUninitializedException:     # an empty list, declared by type
                value = None
            out[name] = coerce(name, () if value is None else value, meta)
        return out

    @_between_blocks
    def _validate_parameters(self, params) -> SetParametersResult:
        try:
            new = self._candidate(params)
            self._check_sink_targets(new, {p.name for p in params})
        except (ParameterError, RecorderError, RerunError) as exc:
            self.get_logger().warning(f"parameter set refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)


    @_between_blocks
    def _apply_parameters(self, params) -> None:
        if self.rig is None:        # not configured: configure reads the parameters
            return
        old = self.config
        new = self._candidate(params)
        self.rig.apply(new)
        if new.fault != old.fault:
            self.get_logger().info(f"fault now {new.fault.type}"
                                   + (f" {new.fault.diameter * 1e3:g} mm on {new.fault.bearing}"
                                      if new.fault.type != "none" else "")
                                   + f" from t = {self.session.time:.3f} s")
            given = {p.name for p in params}
            if (new.fault.start_angle != old.fault.start_angle
                    and "fault.start_angle" not in given):
                self.get_logger().info(
                    f"fault.start_angle = {new.fault.start_angle:.6g} rad (270 deg, the load zone) "
                    "for the outer defect; set fault.start_angle with the type to place it "
                    "elsewhere")
                self._sync_parameter("fault.start_angle", new.fault.start_angle)
            self._warn_unloaded()
        if new.rig.real_time_factor != old.rig.real_time_factor:
            self._anchor()
            self._wake.set()
        if new != old:
            self._resume("a parameter change")
        if new.rig.record_path != old.rig.record_path:
            self.stop_recording()
            if new.rig.record_path:
                self.start_recording(str(path_under_root(new.rig.record_path, self.record_root)))
        rerun_keys = ("rerun", "rerun_target", "rerun_port", "rerun_web_port",
                      "rerun_decimation")
        if any(getattr(new.rig, k) != getattr(old.rig, k) for k in rerun_keys):
            self.stop_rerun()
            if new.rig.rerun != "off":
                self.start_rerun()

    def _warn_unloaded(self) -> None:
        for text in self.session.unloaded_faults():
            self.get_logger().warning(text)

    def _sync_parameter(self, name: str, value) -> None:
        """Show a value the rig chose in the ROS parameter too, once the current set is done."""
        def update():
            self.destroy_timer(timer)
            if self.get_parameter(name).value != value:
                self.set_parameters([Parameter(name, value=value)])
        timer = self.create_timer(0.0, update, clock=self._steady)










    # -- shutdown -----------------------------------------------------------------------

    def close(self) -> None:
        """Stop pacing, then finalise every sink (recordings are closed with their index)."""
        self._stop_pacing()
        self.stop_recording()
        self.stop_rerun(wait=True)
        for sink in self.sinks:
            try:
                sink.close()
            except Exception as exc:  # noqa: BLE001
                self._say("error", f"closing {type(sink).__name__} failed: {exc}")
        self.sinks = []

    def destroy_node(self):
        self._stop_pacing()        # nothing is published through destroyed publishers
        return super().destroy_node()


def check_params_files(argv) -> None:
    """Parse every ``--params-file`` with the rig's loader first, for a precise message.

    rcl reports a malformed file as "Error parsing a event near line N"; this
    names the file, line, column and problem, and unknown or invalid keys too.
    """
    from ..rig.config import load_config

    argv = list(argv)
    for i, arg in enumerate(argv[:-1]):
        if arg == "--params-file":
            load_config(argv[i + 1])
