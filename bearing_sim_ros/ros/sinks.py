"""The rig node's sinks: its recording and its rerun dashboard, started and stopped
between blocks, with the runtime paths checked against ``record_root``.

Mixed into :class:`~bearing_sim_ros.ros.core.RigNodeCore`; no rclpy here.
"""

from __future__ import annotations

from ..io.recorder import (BagRecorder, RecorderError, RecordingSink, check_record_path,
                           path_under_root, recording_metadata, static_messages)
from ..io.rerun_sink import check_target
from ..io.sink_thread import ThreadedSink
from ..rig.config import Config
from .pacing import _between_blocks

__all__ = ["Sinks", "SINK_BATCH"]

#: Blocks handed to a writer thread at once (0.1 s at 50 blocks/s): it wakes ten
#: times a second, not a hundred, and every wake-up costs both threads a trip
#: through the GIL. A SIGKILL loses at most these few blocks more.
SINK_BATCH = 5


class Sinks:
    """Recording and dashboard (a mixin of RigNodeCore)."""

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
