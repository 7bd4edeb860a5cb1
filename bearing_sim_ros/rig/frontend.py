"""The rig: a session, its message stream and the log of what changed at runtime.

The node, the offline CLI and ``bearing-sim regenerate`` all drive a
:class:`Rig`, so they produce the same blocks and the same messages. Every
runtime change (a speed command, a parameter set) becomes an event stamped
with the sample at which it took effect. Sinks (the recorder, rerun) listen
to the events, and a recording can be re-run bit for bit from its config and
its events.

No ROS imports here.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Callable

from .config import Config, from_flat, with_kind_defaults
from .session import Block, Session

if TYPE_CHECKING:                   # imported at first use: simulate --out never needs it
    from ..io.messages import MessageStream, OutMessage

__all__ = ["Rig", "RUNTIME_KEYS", "EVENT_KINDS", "replay"]

#: Kinds of recorded events (``apply_event`` replays speed and config; scenario lines
#: are informational, the scenario itself replays).
EVENT_KINDS = ("speed", "config", "scenario")

#: Keys that may change while the rig runs (all else is fixed at start).
RUNTIME_KEYS = frozenset({
    "fault.type", "fault.bearing", "fault.diameter", "fault.depth", "fault.angle_mode",
    "fault.start_angle", "fault.ball_index",
    "rotor.eccentricity", "speed.max_acceleration",
    "sensor.noise_stddev", "sensor.sensitivity", "sensor.bias_mean", "sensor.bias_stddev",
    "sensor.dynamic_bias_stddev", "sensor.dynamic_bias_correlation_time",
    "real_time_factor", "imu_rate", "markers",
    "record_path", "record_max_bytes", "record_max_duration", "record_compression",
    "rerun", "rerun_target", "rerun_port", "rerun_web_port", "rerun_decimation",
})

#: Keys whose change alters the simulated data (and so must be recorded as events).
DATA_KEYS = frozenset(k for k in RUNTIME_KEYS if k.split(".")[0] in
                      ("fault", "rotor", "speed", "sensor")
                      or k in ("imu_rate", "markers"))


class Rig:
    """One virtual rig and everything that drives it.

    Args:
        config: the starting configuration.
        hardware_id: node name used in diagnostic statuses (``/bearing_sim``).
    """

    def __init__(self, config: Config, hardware_id: str = "/bearing_sim", scenario=None):
        self.config = config
        self.hardware_id = hardware_id
        self.session = Session(config)
        self._stream: MessageStream | None = None
        self.scenario = scenario
        self.events: list[dict] = []
        self.listeners: list[Callable[[dict], None]] = []

    @property
    def stream(self) -> MessageStream:
        """The rig's message stream, made at first use (``simulate --out`` never needs it)."""
        if self._stream is None:
            from ..io.messages import MessageStream

            self._stream = MessageStream(self.config, hardware_id=self.hardware_id)
        return self._stream

    def warm_up(self) -> float:
        """Compile (or load from the cache) everything a block of this rig runs; seconds taken.

        The kernel alone is not enough: the sensor chain, the path and the message
        encoders have compiled parts of their own, which a colcon install (no
        ahead-of-time twins) compiles at first use, some 15 s that the first paced
        block would pay as lag. So a throwaway twin of the rig steps one block. The rig
        itself does not move, and draws nothing from its random streams.
        """
        import time

        start = time.perf_counter()
        self.session.warm_up()
        Rig(self.config, self.hardware_id).step()
        return time.perf_counter() - start

    def before_block(self) -> None:
        """Apply the scenario events due at the next block (call before advancing)."""
        if self.scenario is None:
            return
        for text in self.scenario.apply(self):
            event = {"sample": str(self.session.sample), "time": repr(self.session.time),
                     "kind": "scenario", "text": text}
            for listener in list(self.listeners):   # told, not logged: the scenario replays
                listener(event)

    def step(self, n_samples: int | None = None, messages: bool = True
             ) -> tuple[Block, list[OutMessage]]:
        """Advance one block; returns it with every message it produces.

        ``messages=False`` builds none (an empty list): for a caller whose sinks
        read the block alone, such as ``simulate --out``. The stream's own state
        (IMU filters, ground-truth timing) then does not advance, so a rig must
        not switch between the two while it runs.
        """
        self.before_block()
        block = self.session.advance(n_samples)
        if not messages:
            return block, []
        return block, self.stream.block_messages(block, self.session.ground_truth())

    # -- runtime changes ----------------------------------------------------------------

    def _event(self, kind: str, **data) -> dict:
        event = {"sample": str(self.session.sample), "time": repr(self.session.time),
                 "kind": kind, **{k: str(v) for k, v in data.items()}}
        self.events.append(event)
        for listener in list(self.listeners):
            listener(event)
        return event

    def set_speed(self, target: float) -> None:
        """Ramp to ``target`` rad/s from the next block (raises SpeedCommandError)."""
        self.session.set_speed(target)
        self._event("speed", value=repr(float(target)))

    def candidate(self, changes: dict) -> Config:
        """The config with ``changes`` applied (validated, raises ParameterError)."""
        flat = self.config.flat()
        flat.update(with_kind_defaults(flat, changes))
        return from_flat(flat)

    def apply(self, new: Config) -> list[str]:
        """Switch to ``new`` at the next block, without resetting the state.

        Returns the dotted keys that changed. Only keys in ``RUNTIME_KEYS`` may
        differ; the caller validates that (the node marks the rest read-only).
        """
        old = self.config
        before, after = old.flat(), new.flat()
        changed = [k for k in after if after[k] != before[k]]
        fixed = [k for k in changed if k not in RUNTIME_KEYS]
        if fixed:
            raise ValueError(f"cannot change {', '.join(fixed)} while the rig runs")
        self.config = new
        if new.fault != old.fault:
            self.session.set_fault(new.fault)
        if new.rotor.eccentricity != old.rotor.eccentricity:
            self.session.set_eccentricity(new.rotor.eccentricity)
        if new.speed.max_acceleration != old.speed.max_acceleration:
            self.session.set_max_acceleration(new.speed.max_acceleration)
        if new.sensor != old.sensor:
            self.session.set_sensor(new.sensor)
            if self._stream is not None:          # a stream made later starts from new
                self._stream.set_sensor(new.sensor)
        if new.rig.imu_rate != old.rig.imu_rate and self._stream is not None:
            self._stream.set_imu_rate(new.rig.imu_rate)
        if new.rig.markers != old.rig.markers and self._stream is not None:
            self._stream.set_markers(new.rig.markers)
        data_changes = {k: after[k] for k in changed if k in DATA_KEYS}
        if data_changes:
            self._event("config", changes=json.dumps(data_changes, sort_keys=True))
        return changed

    def apply_event(self, event: dict) -> None:
        """Re-apply a recorded event (for regeneration)."""
        if event["kind"] == "speed":
            self.set_speed(float(event["value"]))
        elif event["kind"] == "config":
            self.apply(self.candidate(json.loads(event["changes"])))
        elif event["kind"] == "scenario":
            pass                    # informational: the scenario itself replays
        else:
            raise ValueError(f"unknown event kind {event['kind']!r}")


def replay(rig: Rig, events: list[dict], n_blocks: int, on_block=None) -> None:
    """Run ``n_blocks`` blocks, applying each event at the sample it was recorded at."""
    pending = sorted(events, key=lambda e: int(e["sample"]))
    for _ in range(n_blocks):
        while pending and int(pending[0]["sample"]) <= rig.session.sample:
            rig.apply_event(pending.pop(0))
        block, messages = rig.step()
        if on_block is not None:
            on_block(block, messages)

