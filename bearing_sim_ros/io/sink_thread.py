"""A sink's work on a thread of its own, so the pacing thread never waits on a disk or a viewer.

A recorder finishing a chunk (a 1 MB ``pwrite``, its index, ``metadata.yaml``)
or the rerun sink sending a batch takes 10 to 50 ms now and then: longer than
a block period. :class:`ThreadedSink` hands the calls (``set_truth``, ``write``,
``on_event``) of each block, or of ``batch`` blocks, over as one item on a
bounded queue that one writer thread works through in order, so the sink sees
exactly the calls it would have seen, and the caller only pays for the
hand-over.

*Falling behind.* When the queue is full, the caller waits for room (nothing
is ever dropped) and :attr:`waits` counts it; after ``stall`` seconds without
room it raises :class:`SinkStalled`, and the caller drops the sink as it would
one that failed. *Errors* raised by the sink in the thread come back to the
caller at its next call. :meth:`close` works off the queue, then closes the
sink; a SIGKILL costs the sink's own unwritten data plus the calls still
queued (none in steady state, at most ``max_blocks`` blocks) and those held
for the next batch (fewer than ``batch`` blocks).
"""

from __future__ import annotations

import queue
import threading
import time

__all__ = ["ThreadedSink", "SinkStalled", "name_os_thread"]

_STOP = object()


def name_os_thread(name: str) -> None:
    """Give the calling thread ``name`` (15 bytes at most) where ``top -H`` and ``ps -L`` see it.

    Python names its threads for itself only; without this every thread of the
    node shows as the process's name. Linux only: elsewhere it does nothing.
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.prctl(15, name.encode()[:15] + b"\0", 0, 0, 0)          # PR_SET_NAME
    except (OSError, AttributeError):
        pass


class SinkStalled(RuntimeError):
    """The writer thread made no room in the queue for ``stall`` seconds."""


class ThreadedSink:
    """Runs ``sink``'s calls in order on a writer thread.

    Args:
        sink: an object with ``write(block, messages)`` and ``close()``, and
            optionally ``set_truth(truth)`` and ``on_event(event)``.
        max_blocks: blocks the queue holds; 20 is 0.4 s at the default 50 blocks/s.
        stall: seconds the caller waits for room before :class:`SinkStalled`
            (default 5 s).
        name: the thread's name.
        batch: blocks handed over at once. The writer thread then wakes once per
            ``batch`` blocks rather than twice per block, and each wake-up costs a
            thread switch and a trip through the GIL for both threads. The calls
            held back (at most ``batch - 1`` blocks) go over at the next full
            batch, an event, :meth:`drain` or :meth:`close`; a SIGKILL loses them
            too.

    Other attributes are the wrapped sink's (``recorder``, ``path``, ``url``...).
    """

    def __init__(self, sink, *, max_blocks: int = 20, stall: float = 5.0,
                 name: str = "sink-writer", batch: int = 1):
        self.inner = sink
        self.stall = float(stall)
        self.batch = max(1, int(batch))
        self.waits = 0              # hand-overs that found the queue full
        self.high_water = 0         # most hand-overs ever queued at once
        self.error: BaseException | None = None
        self._failed: BaseException | None = None
        self._held: list = []       # calls not handed over yet (fewer than batch writes)
        self._held_writes = 0
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, int(max_blocks) // self.batch))
        self._closed = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def __getattr__(self, name):
        # Only reached for names this class lacks: the wrapped sink's attributes.
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    # -- the caller's side --------------------------------------------------------------

    def write(self, block, messages) -> None:
        self._put("write", block, messages)

    def set_truth(self, truth) -> None:
        if hasattr(self.inner, "set_truth"):
            self._put("set_truth", truth)

    def on_event(self, event: dict) -> None:
        if hasattr(self.inner, "on_event"):
            self._put("on_event", event)

    @property
    def queued(self) -> int:
        """Hand-overs waiting for the writer thread now."""
        return self._queue.qsize()

    def drain(self, timeout: float = 10.0) -> None:
        """Wait until every call so far has run (and raise what one of them raised), for at
        most ``timeout`` s (default 10 s), or until the writer thread is gone."""
        self._hand_over()
        deadline = time.monotonic() + timeout
        while self._queue.unfinished_tasks and time.monotonic() < deadline:
            if not self._thread.is_alive():
                break
            time.sleep(0.001)
        self._raise()

    def close(self, timeout: float = 60.0) -> None:
        """Run what is queued, then close the sink (in this thread, after the writer ends),
        waiting at most ``timeout`` s (default 60 s) for the writer. A second call does
        nothing.

        Raises:
            SinkStalled: the writer thread is still busy after ``timeout`` s; the
                sink is left open rather than closed under a write in progress.
        """
        if self._closed:
            return
        if self._held and self.error is None and self._failed is None:
            self._hand_over()
        self._closed = True
        if self._thread.is_alive():
            self._queue.put(_STOP)
            self._thread.join(timeout)
            if self._thread.is_alive():
                raise SinkStalled(f"{type(self.inner).__name__}: its writer thread is still "
                                  f"busy after {timeout:g} s; not closed")
        self.inner.close()

    def _put(self, method: str, *args) -> None:
        self._raise()
        if self._closed:
            raise RuntimeError(f"{type(self.inner).__name__} is closed")
        self._held.append((method, args))
        if method == "write":
            self._held_writes += 1
        if self._held_writes >= self.batch or method == "on_event":
            self._hand_over()

    def _hand_over(self) -> None:
        if not self._held:
            return
        item, self._held, self._held_writes = self._held, [], 0
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self.waits += 1
            try:
                self._queue.put(item, timeout=self.stall)
            except queue.Full:
                raise SinkStalled(f"{type(self.inner).__name__} fell {self.stall:g} s behind "
                                  "(its writer thread made no progress)") from None
        self.high_water = max(self.high_water, self._queue.qsize())

    def _raise(self) -> None:
        if self.error is not None:
            error, self.error = self.error, None
            self._failed = error
            raise error
        if self._failed is not None:    # once failed, every later call says so
            raise RuntimeError(f"{type(self.inner).__name__} failed earlier: {self._failed}")

    # -- the writer thread --------------------------------------------------------------

    def _run(self) -> None:
        name_os_thread(self._thread.name)
        failed = False
        while True:
            item = self._queue.get()
            try:
                if item is _STOP:
                    return
                for method, args in item:
                    if failed:
                        break           # the caller hears of the error and drops the sink
                    try:
                        getattr(self.inner, method)(*args)
                    except BaseException as exc:  # noqa: BLE001 - handed to the caller
                        self.error = exc
                        failed = True
            finally:
                self._queue.task_done()
