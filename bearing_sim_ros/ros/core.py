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
import functools
import gc
import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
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

from ..config import Config, KNOWN_KEYS, from_flat
from ..io import messages
from ..io.recorder import (BagRecorder, RecorderError, RecordingSink, check_record_path,
                           path_under_root, recording_metadata, static_messages)
from ..io.rerun_sink import RerunError, check_target
from ..io.sink_thread import ThreadedSink, name_os_thread
from ..physics.params import ParameterError
from ..rig import Rig
from ..simulation import IntegratorError, SpeedCommandError
from .convert import MSG_CLASSES, to_msg
from .dashboard import Dashboard
from .lifecycle import context_down

__all__ = ["RigNodeCore", "PUBLISHER_QOS", "check_params_files"]

PUBLISHER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_LAST, depth=10)

MAX_CATCH_UP = 5      # blocks per tick when behind
MAX_LAG = 1.0         # wall seconds behind before pacing is re-anchored
BURST = 0.02          # wall seconds of work per tick when real_time_factor is 0
YIELD = 2e-4          # s the pacing thread sleeps between bursts, so callbacks get the lock
IDLE = 0.5            # s between looks while streaming is stopped (a change wakes it sooner)
#: Blocks handed to a writer thread at once (0.1 s at 50 blocks/s): it wakes ten
#: times a second, not a hundred, and every wake-up costs both threads a trip
#: through the GIL. A SIGKILL loses at most these few blocks more.
SINK_BATCH = 5
STARTUP_WAIT = 10.0   # s the first block waits at most for a dashboard asked for at launch
LATENCY_WINDOW = 3000  # blocks kept for latency percentiles
SWITCH_INTERVAL = 5e-4  # s, the most the pacing thread waits for the GIL at a hand-over


def _between_blocks(method):
    """Run ``method`` under the node's lock, so between two blocks of the pacing thread."""
    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)
    return locked


class RigNodeCore:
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
            from ..scenario import load_scenario
            scenario = load_scenario(config.rig.scenario)     # ScenarioError stops start-up
        rig = Rig(config, hardware_id=self.get_fully_qualified_name(), scenario=scenario)
        compile_time = rig.warm_up()
        if compile_time > 1.0:
            self.get_logger().info(f"compiled the stepping kernel in {compile_time:.1f} s "
                                   "(cached for later starts)")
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

    def _anchor(self) -> None:
        """Tie the current simulation sample to the current wall time."""
        first = self._anchor_wall is None
        self._anchor_wall = self._wall()
        self._anchor_sample = self.session.sample
        if first:    # the achieved rate is measured from the first block on
            self._window = (self._anchor_wall, self.session.time)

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

    def _begin(self) -> None:
        """First spin of the executor: start the pacing thread."""
        with self._lock:
            if self._begin_timer is not None:
                self.destroy_timer(self._begin_timer)
                self._begin_timer = None
            if self._pacer is None and not self._halt.is_set():
                self._start_pacing()

    def _start_pacing(self) -> None:
        """Start streaming: the pacing thread, from the current state."""
        self._halt.clear()
        self._pacer = threading.Thread(target=self._pace, name="pacing", daemon=True)
        self._pacer.start()

    def _pace(self) -> None:
        """The pacing thread: each block when it is due, and no wake-up in between."""
        name_os_thread("pacing")
        # A dashboard asked for at launch is up before the first block: the viewer sees
        # the run from t = 0, and importing rerun and starting its server (about a
        # second of the GIL) do not compete with the first blocks' deadlines. Bounded,
        # so a viewer that hangs delays the stream by STARTUP_WAIT at most.
        end = time.monotonic() + STARTUP_WAIT
        while not self._halt.is_set() and not self.dashboard.wait_opening(0.1):
            if time.monotonic() > end:
                self._say("warning", f"rerun {self.dashboard.mode} still opening after "
                                     f"{STARTUP_WAIT:g} s; streaming starts without it")
                break
        while not self._halt.is_set():
            try:
                with self._lock:
                    delay = self.tick()
            except Exception as exc:  # noqa: BLE001 - reported, and a change retries
                with self._lock:
                    self.integrator_error = f"the pacing thread failed: {exc!r}"
                self._say("error", f"{self.integrator_error}; streaming stopped; a parameter "
                                   "change or speed command retries")
                delay = None
            if delay is None:
                delay = IDLE
            if delay > 0.0:
                self._wake.wait(delay)
                self._wake.clear()
            else:
                time.sleep(YIELD)

    def _stop_pacing(self) -> None:
        self._halt.set()
        self._wake.set()
        pacer, self._pacer = self._pacer, None
        if pacer is not None and pacer is not threading.current_thread():
            pacer.join()

    def _due_wall(self, sample: int) -> float:
        """Wall time at which ``sample`` is due under the current anchor (s)."""
        if self._anchor_wall is None:
            self._anchor()
        fs = self.config.sampling.rate
        return self._anchor_wall + (sample - self._anchor_sample) / (fs * self.real_time_factor)

    def tick(self) -> float | None:
        """Produce the blocks that are due (the pacing thread calls it under the lock).

        Returns:
            Wall seconds until the next block is due (0: go on at once), or None
            while streaming is stopped.
        """
        if self.integrator_error:
            return None
        if self._anchor_wall is None:
            self._anchor()
        n = self.config.sampling.block_size
        if self.real_time_factor == 0:
            deadline = self._wall() + BURST
            while self._wall() < deadline:
                if self.step() is None:
                    return None
            return 0.0
        produced = 0
        while self._due_wall(self.session.sample + n) <= self._wall():
            if produced == MAX_CATCH_UP:
                return 0.0
            if self.step() is None:
                return None
            produced += 1
        lag = self._wall() - self._due_wall(self.session.sample + n)
        if lag > MAX_LAG:
            self.re_anchors += 1
            self.get_logger().warning(
                f"{lag:.2f} s behind real time at real_time_factor {self.real_time_factor:g}; "
                "re-anchoring pacing (the stream stays contiguous, simulation time falls "
                "behind wall time)")
            self._anchor()
        return max(0.0, self._due_wall(self.session.sample + n) - self._wall())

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

    def _check_sink_targets(self, new: Config, names: set) -> None:
        """What a DDS peer may point the sinks at: paths under record_root, loopback viewers.

        Raises:
            RecorderError, RerunError: naming the value and the limit it breaks.
        """
        r = new.rig
        if "record_path" in names and r.record_path and r.record_path != self.config.rig.record_path:
            check_record_path(path_under_root(r.record_path, self.record_root))
        if r.rerun == "save" and ({"rerun", "rerun_target"} & names) and r.rerun_target:
            path_under_root(r.rerun_target, self.record_root)
        if r.rerun == "connect" and ({"rerun", "rerun_target", "rerun_port"} & names):
            check_target(r.rerun_target or f"rerun+http://127.0.0.1:{r.rerun_port}/proxy",
                         r.rerun_allow_remote)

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

    # -- recording ----------------------------------------------------------------------

    @_between_blocks
    def start_recording(self, path: str) -> bool:
        """Record every rig topic from the next block into a new bag at ``path``.

        A path that cannot be written is logged with the reason; the rig keeps
        streaming either way. Returns whether recording started.
        """
        c = self.config.rig
        fqn = self.get_fully_qualified_name()
        try:
            recorder = BagRecorder(
                path, recording_metadata(self.config, source="node", node=fqn,
                                         start_sample=self.session.sample,
                                         scenario=(self.rig.scenario.text
                                                   if self.rig.scenario else "")),
                chunk_size=c.record_chunk_size, compression=c.record_compression,
                max_bytes=c.record_max_bytes, max_duration=c.record_max_duration,
                static=static_messages(self.config, self.session.time))
        except RecorderError as exc:
            self.recording_error = str(exc)
            self.get_logger().error(f"{exc}; streaming goes on without recording")
            return False
        for event in self.rig.events:       # what happened before the recording began
            recorder.add_event(event)
        # Chunk writes and metadata.yaml go to a writer thread: the pacing thread only
        # queues each block (and waits, counted, if the disk falls behind).
        self.recording = ThreadedSink(
            RecordingSink(recorder, node=fqn, min_free_bytes=c.record_min_free_bytes),
            name="record-writer", batch=SINK_BATCH)
        self.sinks.append(self.recording)
        self.recording_error = ""
        rate = 6 * self.config.sampling.rate * 2 * 8 / 1e6
        self.get_logger().info(f"recording to {path} (about {rate:.1f} MB/s before "
                               "compression) until record_path is cleared or the node stops")
        return True

    @_between_blocks
    def start_rerun(self, background: bool = True) -> None:
        """Open the rerun dashboard (off the pacing thread unless ``background=False``)."""
        sink = self.dashboard.start(self.config, background)
        if sink is not None:
            self.sinks.append(sink)

    @_between_blocks
    def stop_rerun(self, wait: bool = False) -> None:
        """Close the dashboard; its last flush runs off the pacing thread unless ``wait``."""
        sink = self.dashboard.stop(wait)
        if sink is not None and sink in self.sinks:
            self.sinks.remove(sink)

    @property
    def viewer(self):
        """The rerun sink in use, or None."""
        return self.dashboard.sink

    @property
    def viewer_error(self) -> str:
        return self.dashboard.error

    @_between_blocks
    def stop_recording(self) -> None:
        """Finalise the current recording, if any; the last block in it is the last one
        published before the call."""
        if self.recording is None:
            return
        sink, self.recording = self.recording, None
        if sink in self.sinks:
            self.sinks.remove(sink)
        try:
            sink.close()
            self._say("info", f"recording {sink.recorder.path} finalised "
                              f"({sum(sink.recorder.counts.values())} messages)")
        except RecorderError as exc:
            self.recording_error = str(exc)
            self._say("error", str(exc))

    # -- diagnostics --------------------------------------------------------------------

    def latency_percentiles(self) -> tuple[float, float]:
        """(p50, p99) of block latency over the recent window (s), NaN before any block."""
        if not self._latency:
            return math.nan, math.nan
        arr = np.asarray(self._latency)
        return float(np.percentile(arr, 50)), float(np.percentile(arr, 99))

    @_between_blocks
    def publish_diagnostics(self) -> None:
        """The 1 Hz ``/diagnostics`` status: pacing, losses, rejections, integrator."""
        now, sim = self._wall(), self.session.time
        w0, s0 = self._window
        achieved = math.nan
        if self._anchor_wall is not None and now - w0 >= 0.5:   # too short a window is noise
            achieved = (sim - s0) / (now - w0)
            self._window = (now, sim)
        p50, p99 = self.latency_periods()
        target = self.real_time_factor
        lag = (now - self._due_wall(self.session.sample)
               if target > 0 and self._anchor_wall is not None
               and self.streaming_state == "on" else 0.0)
        behind = (target > 0 and math.isfinite(achieved) and achieved < 0.95 * target
                  and self.streaming_state == "on")
        if self.streaming_state == "inactive":
            level, text = messages.OK, "inactive (lifecycle): configured, not streaming"
        elif self.integrator_error:
            level, text = messages.ERROR, (f"streaming stopped: {self.integrator_error}; a "
                                           "parameter change or speed command retries")
        elif self.recording_error:
            level, text = messages.WARN, f"recording failed: {self.recording_error}"
        elif behind or lag > 2.0 / self.config.sampling.block_rate:
            level, text = messages.WARN, (f"behind real time: achieved {achieved:.3f} of "
                                          f"{target:g}, lag {lag:.3f} s")
        else:
            level, text = messages.OK, "streaming"
        if level == messages.WARN and now - self._behind_logged > 10.0:
            self._behind_logged = now
            self.get_logger().warning(text)
        hw = self.get_fully_qualified_name()
        values = {
            "real_time_factor_target": target, "real_time_factor_achieved": achieved,
            "sim_time_s": sim, "lag_s": lag, "blocks_published": self.blocks_published,
            "dropped_blocks": self.dropped, "overruns": self.overruns,
            "re_anchors": self.re_anchors, "latency_p50_blocks": p50,
            "latency_p99_blocks": p99, "rejected_speed_commands": self.rejected_commands,
            "integrator_steps": self.session.steps,
            "streaming": ("stopped" if self.integrator_error else self.streaming_state),
            "integrator_error": self.integrator_error or "none",
            "sinks": ",".join(type(s).__name__ for s in self.sinks) or "none",
            "recording": (str(self.recording.recorder.path) if self.recording else
                          (f"failed: {self.recording_error}" if self.recording_error else "off")),
            "record_root": str(self.record_root),
            "record_min_free_bytes": self.config.rig.record_min_free_bytes,
            "record_free_bytes": self.recording.free if self.recording else -1,
            "rerun": self.dashboard.status(self.config.rig.rerun),
            # Blocks for which the pacing thread had to wait for a sink's writer thread.
            "record_writer_waits": self.recording.waits if self.recording else 0,
            "rerun_writer_waits": getattr(self.viewer, "waits", 0),
        }
        out = messages.diagnostics(hw, sim, [(level, f"{hw}: rig", text, values)])
        try:
            self._pubs["/diagnostics"].publish(to_msg(out))
        except Exception:  # noqa: BLE001
            if not context_down(self):
                raise

    def latency_periods(self) -> tuple[float, float]:
        """(p50, p99) block latency in block periods."""
        p50, p99 = self.latency_percentiles()
        period = 1.0 / self.config.sampling.block_rate
        return p50 / period, p99 / period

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
    from ..config import load_config

    argv = list(argv)
    for i, arg in enumerate(argv[:-1]):
        if arg == "--params-file":
            load_config(argv[i + 1])
