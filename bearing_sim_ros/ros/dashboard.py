"""The node's rerun dashboard, opened and closed off the pacing thread.

Reaching a viewer or starting the rerun server can take seconds (a connect
waits out its timeout), and a last flush too. So :class:`Dashboard` opens the
sink on a thread of its own and hands it over between blocks (:meth:`adopt`),
and closes it on another. Each start supersedes the ones before it: a sink
that finishes opening after a later change is closed, never used. A close that
still holds its port finishes before the next opening starts.

No rclpy here: the node passes a ``say(level, text)`` logger.
"""

from __future__ import annotations

import collections
import gc
import threading
import time

__all__ = ["Dashboard"]


class Dashboard:
    """One rerun sink at a time, for a node whose pacing thread must never wait."""

    def __init__(self, say, batch: int = 1):
        self.say = say
        self.batch = batch          # blocks handed to the writer thread at once
        self.sink = None            # the adopted RerunSink, or None
        self.error = ""             # why the last one failed ("" = none)
        self.mode = "off"
        self._opened: collections.deque = collections.deque()   # (generation, sink, error)
        self._generation = 0
        self._threads: list[threading.Thread] = []

    @property
    def pending(self) -> bool:
        """A finished opening waits to be adopted."""
        return bool(self._opened)

    def start(self, config, background: bool = True):
        """Open the dashboard the ``rerun*`` keys of ``config`` describe.

        With ``background=False`` (a ``save`` dashboard at start-up, so the file
        has every block) it opens here and the new sink is returned; else None,
        and :meth:`adopt` hands it over once it is ready.
        """
        from ..io.rerun_sink import RerunSink
        from ..io.sink_thread import ThreadedSink

        c = config.rig
        self.mode = c.rerun
        self._generation += 1
        generation = self._generation
        kwargs = dict(port=c.rerun_port, web_port=c.rerun_web_port,
                      decimation=c.rerun_decimation, allow_remote=c.rerun_allow_remote,
                      # The node runs unbounded: a saved .rrd without rerun's footer,
                      # whose chunk manifest would grow in memory for as long as it runs.
                      footer=False)
        closing = [t for t in self._threads if t.name == "rerun-close" and t.is_alive()]

        def open_sink():
            for t in closing:
                t.join(timeout=10.0)
            try:
                # Batches go out on a writer thread: the pacing thread only queues blocks.
                sink = ThreadedSink(RerunSink(config, c.rerun, c.rerun_target, **kwargs),
                                    name="rerun-writer", batch=self.batch)
                error = ""
                gc.freeze()     # rerun's modules, just imported, live as long as the node
            except Exception as exc:  # noqa: BLE001 - any failure is reported, never raised
                sink, error = None, str(exc)
            self._opened.append((generation, sink, error))

        self.error = ""
        if not background:
            open_sink()
            return self.adopt()
        self._spawn(open_sink, f"rerun-{c.rerun}")
        return None

    def wait_opening(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the openings in flight; True if none is left."""
        end = time.monotonic() + timeout
        for thread in [t for t in self._threads if t.name != "rerun-close"]:
            thread.join(max(0.0, end - time.monotonic()))
        return not any(t.is_alive() for t in self._threads if t.name != "rerun-close")

    def adopt(self):
        """Take what the opening thread finished; returns the new sink, or None."""
        adopted = None
        while self._opened:
            generation, sink, error = self._opened.popleft()
            if generation != self._generation:           # superseded by a later change
                if sink is not None:
                    self._close(sink)
                continue
            if sink is None:
                self.sink, self.error = None, error
                self.say("warning", f"rerun {self.mode} failed: {error}; the rig goes on "
                                    "without it")
                continue
            self.sink, self.error, adopted = sink, "", sink
            where = {"save": sink.path, "connect": sink.url}.get(self.mode)
            if self.mode == "serve":
                where = (f"{sink.url} (127.0.0.1 only): `rerun --connect {sink.url}`"
                         + (f", or open {sink.web_url}" if sink.web_url else ""))
            self.say("info", f"rerun {self.mode}: {where}")
        return adopted

    def failed(self, exc: Exception) -> None:
        """The sink broke while writing (the node has dropped and closed it)."""
        self.sink, self.error = None, str(exc)

    def stop(self, wait: bool = False):
        """Close the dashboard (off this thread unless ``wait``); returns the sink it had."""
        self._generation += 1                             # an opening in flight is superseded
        sink, self.sink = self.sink, None
        if wait:
            for thread in self._threads:
                thread.join(timeout=10.0)
            self._threads = []
            while self._opened:
                _, late, _ = self._opened.popleft()
                if late is not None:
                    late.close()
            if sink is not None:
                try:
                    sink.close()
                except Exception as exc:  # noqa: BLE001
                    self.say("warning", f"closing rerun: {exc}")
        elif sink is not None:
            self._close(sink)
        self._threads = [t for t in self._threads if t.is_alive()]
        return sink

    def status(self, mode: str) -> str:
        """The ``rerun`` value of ``/diagnostics``."""
        if self.sink is not None:
            return mode
        if self.error:
            return f"failed: {self.error}"
        return "opening" if mode != "off" else "off"

    def _close(self, sink) -> None:
        def close():
            try:
                sink.close()
            except Exception as exc:  # noqa: BLE001
                self.say("warning", f"closing rerun: {exc}")
        self._spawn(close, "rerun-close")

    def _spawn(self, target, name: str) -> None:
        thread = threading.Thread(target=target, name=name, daemon=True)
        self._threads.append(thread)
        thread.start()
