"""Sinks on a writer thread: nothing lost or reordered, errors and stalls reported, memory bounded."""

import gc
import signal
import threading
import time
import tracemalloc

import numpy as np
import pytest

from bearing_sim_ros.io.recorder import BagRecorder
from bearing_sim_ros.io.sink_thread import SinkStalled, ThreadedSink

from bag_helpers import wait_for_bag, block_arrays, rosbags_messages
from conftest import PAPER
from timing import bound


class Calls:
    """A sink that notes every call; ``gate`` (when set) holds its first write."""

    def __init__(self, gate=None, fail_at=None):
        self.calls, self.closed, self.gate, self.fail_at = [], False, gate, fail_at
        self.thread = None

    def set_truth(self, truth):
        self.calls.append(("truth", truth))

    def write(self, block, messages):
        self.thread = threading.current_thread()
        if self.gate is not None and len(self.calls) == 0:
            assert self.gate.wait(bound(10.0))
        if self.fail_at is not None and block == self.fail_at:
            raise OSError(28, "No space left on device")
        self.calls.append(("write", block))

    def on_event(self, event):
        self.calls.append(("event", event))

    def close(self):
        self.closed = True


def test_calls_arrive_in_order_and_the_caller_does_not_wait_for_the_sink():
    gate = threading.Event()
    inner = Calls(gate=gate)
    sink = ThreadedSink(inner, max_blocks=64)
    expected = []
    for k in range(20):
        sink.set_truth(k)
        sink.write(k, None)
        expected += [("truth", k), ("write", k)]
        if k == 7:
            sink.on_event({"kind": "speed"})
            expected.append(("event", {"kind": "speed"}))
    # The sink is still held in its first write, yet every call has returned.
    assert inner.calls in ([], [("truth", 0)])
    assert sink.waits == 0 and sink.queued >= 20    # a hand-over per block, one event
    gate.set()
    sink.drain()
    assert inner.calls == expected
    assert inner.thread is not threading.current_thread()
    sink.close()
    assert inner.closed


def test_a_full_queue_makes_the_caller_wait_and_counts_it_but_loses_nothing():
    gate = threading.Event()
    inner = Calls(gate=gate)
    sink = ThreadedSink(inner, max_blocks=4)
    threading.Timer(0.2, gate.set).start()
    t0 = time.monotonic()
    for k in range(12):
        sink.write(k, None)
    assert time.monotonic() - t0 >= 0.15          # it waited for the gate
    assert sink.waits >= 1 and sink.high_water <= 4
    sink.close()
    assert [c[1] for c in inner.calls] == list(range(12))


def test_a_stalled_sink_is_reported_not_waited_for_forever():
    gate = threading.Event()
    sink = ThreadedSink(Calls(gate=gate), max_blocks=2, stall=0.2)
    with pytest.raises(SinkStalled, match="fell 0.2 s behind"):
        for k in range(10):
            sink.write(k, None)
    gate.set()
    sink.close()


def test_an_error_in_the_writer_reaches_the_caller_and_later_calls_are_refused():
    inner = Calls(fail_at=3)
    sink = ThreadedSink(inner)
    end = time.monotonic() + bound(10)
    with pytest.raises(OSError, match="No space"):
        k = 0
        while time.monotonic() < end:            # until the writer's failure comes back
            sink.write(k, None)
            k += 1
            time.sleep(0.002)
    assert [c[1] for c in inner.calls] == [0, 1, 2]     # nothing after the failure ran
    with pytest.raises(RuntimeError, match="failed earlier: .*No space"):
        sink.write(99, None)
    sink.close()
    assert inner.closed


def test_attributes_are_the_wrapped_sinks():
    inner = Calls()
    inner.path = "/tmp/x.rrd"
    sink = ThreadedSink(inner)
    assert sink.path == "/tmp/x.rrd" and sink.inner is inner
    with pytest.raises(AttributeError):
        sink.no_such_attribute
    sink.close()


def test_a_recording_split_into_files_holds_bounded_memory(tmp_path):
    """A finished file must not keep its chunk index: memory may not grow with the files."""
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=4096, max_bytes=64 * 1024)
    payload = bytes(900)

    def write(n_files):
        start = len(rec.files)
        k = 0
        while len(rec.files) < start + n_files:
            rec.write(f"/t{k % 6}", "std_msgs/msg/Float64MultiArray", k * 1e-3, payload)
            k += 1

    write(5)
    gc.collect()
    tracemalloc.start()
    write(2)
    gc.collect()
    before = tracemalloc.get_traced_memory()[0]
    write(30)                      # 30 files of 16 chunks: ~500 kB of index if kept
    gc.collect()
    grown = tracemalloc.get_traced_memory()[0] - before
    tracemalloc.stop()
    rec.close()
    assert len(rec.files) >= 37
    assert grown < 60_000, f"{grown} B held for 30 finished files"


@pytest.mark.ros
def test_the_node_killed_while_recording_loses_at_most_the_chunk_and_the_queue(tmp_path):
    from rig_harness import start_node, stop
    bag = tmp_path / "nodekill"
    proc = start_node("--params-file", str(PAPER), "-p", f"record_path:={bag}",
                      "-p", f"record_root:={tmp_path}")
    wait_for_bag(bag, 12e6)
    stop(proc, sig=signal.SIGKILL)
    size = (bag / "nodekill_0.mcap").stat().st_size
    msgs = rosbags_messages(bag)
    data = sum(len(m[3].data) * 8 for m in msgs if m[1] == "std_msgs/msg/Float64MultiArray")
    # On disk: everything but the chunk in progress (1 MiB) and the blocks queued (20
    # calls, 10 blocks of 6 x 960 doubles = 0.46 MB), plus one block's messages.
    assert data > size - 2.5e6
    for topic in ("/bearing_sim/right/accel", "/bearing_sim/left/displacement"):
        _, seq, _ = block_arrays(msgs, topic)
        assert seq.size > 100 and np.array_equal(seq, np.arange(seq.size))


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="Linux /proc")
def test_the_writer_thread_shows_its_name_to_top_and_ps():
    """``top -H`` and ``ps -L`` read a thread's name from /proc: a writer thread that
    falls behind must be told apart from the pacing thread there, not show as python."""
    inner = Calls()
    sink = ThreadedSink(inner, name="record-writer-and-more")
    try:
        sink.write(0, [])
        sink.drain()
        tid = inner.thread.native_id
        with open(f"/proc/self/task/{tid}/comm") as f:
            assert f.read().strip() == "record-writer-a"          # the kernel keeps 15 bytes
    finally:
        sink.close()


def test_a_batching_sink_wakes_its_writer_once_per_batch_and_loses_nothing():
    """batch=5: calls go over five blocks at a time, in order; an event goes over at once
    (with what is held before it), and drain and close hand over the remainder."""
    inner = Calls()
    sink = ThreadedSink(inner, batch=5)
    for k in range(4):
        sink.set_truth(k)
        sink.write(k, None)
    time.sleep(0.05)
    assert inner.calls == [] and sink.queued == 0          # held: four blocks, no wake-up
    sink.write(4, None)
    sink.drain()
    assert [c for c in inner.calls if c[0] == "write"] == [("write", k) for k in range(5)]
    sink.write(5, None)
    sink.on_event({"kind": "speed"})
    end = time.monotonic() + bound(10)           # an event wakes the writer at once
    while ("event", {"kind": "speed"}) not in inner.calls and time.monotonic() < end:
        time.sleep(0.005)
    assert inner.calls[-2:] == [("write", 5), ("event", {"kind": "speed"})]
    sink.write(6, None)
    sink.write(7, None)
    sink.close()
    assert [c[1] for c in inner.calls if c[0] == "write"] == list(range(8))
    assert inner.closed


def test_the_queue_holds_max_blocks_in_batches_on_a_daemon_thread():
    for kw, size, batch in (({}, 20, 1), ({"batch": 5}, 4, 5), ({"batch": 3}, 6, 3),
                            ({"batch": 0}, 20, 1), ({"max_blocks": 3, "batch": 5}, 1, 5)):
        s = ThreadedSink(Calls(), **kw)
        try:
            assert (s._queue.maxsize, s.batch) == (size, batch), kw
            assert isinstance(s._queue.maxsize, int)
            assert s._thread.daemon                  # never keeps a dying process alive
            assert (s.waits, s.high_water) == (0, 0)
        finally:
            s.close()


def test_naming_the_os_thread_shows_in_proc_and_is_harmless_where_it_cannot(monkeypatch):
    import ctypes

    from bearing_sim_ros.io import sink_thread

    seen = {}

    def run():
        sink_thread.name_os_thread("a-very-long-thread-name")
        seen["comm"] = open(f"/proc/self/task/{threading.get_native_id()}/comm").read().strip()
    t = threading.Thread(target=run)
    t.start()
    t.join()
    assert seen["comm"] == "a-very-long-thr"           # the kernel's 15 bytes
    for problem in (OSError("no libc"), AttributeError("no prctl")):
        def broken(*a, problem=problem):
            raise problem
        monkeypatch.setattr(ctypes, "CDLL", broken)
        sink_thread.name_os_thread("x")                 # nothing raised


def documented(text, pattern):
    """The number a docstring gives for a default (``pattern`` holds one group)."""
    import re
    return float(re.search(pattern, " ".join(text.split())).group(1))


def test_the_caller_waits_the_documented_stall_for_room():
    stall = documented(ThreadedSink.__init__.__doc__ or ThreadedSink.__doc__,
                       r"before :class:`SinkStalled` \(default (\d+(?:\.\d+)?) s\)")
    assert stall == 5.0
    gate = threading.Event()
    inner = Calls(gate=gate)
    sink = ThreadedSink(inner, max_blocks=1)
    asked = []
    real_put = sink._queue.put

    def put(item, block=True, timeout=None):
        if block:                                    # the wait for room, not put_nowait
            asked.append(timeout)
            threading.Timer(0.05, gate.set).start()
        return real_put(item, block, timeout)
    sink._queue.put = put
    sink.write(0, None)
    end = time.monotonic() + bound(10)
    while inner.thread is None and time.monotonic() < end:     # the writer holds block 0
        time.sleep(0.002)
    sink.write(1, None)                                          # fills the queue
    sink.write(2, None)                                          # finds it full: waits
    assert asked == [stall] and sink.waits == 1                  # one wait, counted once
    sink.close()
    assert [c[1] for c in inner.calls] == [0, 1, 2]


class FakeClock:
    """time.monotonic that moves 1 s on every reading; time.sleep that only counts."""

    def __init__(self):
        self.now, self.sleeps, self.readings = 1000.0, [], 0

    def monotonic(self):
        self.now += 1.0
        self.readings += 1
        return self.now

    def sleep(self, s):
        self.sleeps.append(s)


def test_drain_gives_up_after_the_documented_timeout_or_when_the_writer_is_gone(monkeypatch):
    from bearing_sim_ros.io import sink_thread

    timeout = documented(ThreadedSink.drain.__doc__, r"most ``timeout`` s \(default (\d+) s\)")
    assert timeout == 10.0
    gate = threading.Event()
    sink = ThreadedSink(Calls(gate=gate))
    sink.write(0, None)                                # the writer is held by the gate
    clock = FakeClock()
    monkeypatch.setattr(sink_thread, "time", clock)
    sink.drain()
    # Readings at +1 ... +9 s are before the deadline (+10 s): nine polls, each short.
    assert len(clock.sleeps) == timeout - 1 and max(clock.sleeps) <= 0.01
    gate.set()
    monkeypatch.undo()
    sink.close()
    # A writer thread that is gone: drain returns at once, without polling.
    dead = ThreadedSink(Calls(gate=threading.Event()))
    dead.write(0, None)
    dead._queue.put(sink_thread._STOP)
    dead._queue.unfinished_tasks += 1                  # a call still counted as pending
    dead._thread.join(0.01)
    dead.inner.gate.set()
    dead._thread.join(bound(10))
    assert not dead._thread.is_alive()
    clock = FakeClock()
    monkeypatch.setattr(sink_thread, "time", clock)
    dead.drain()
    assert clock.sleeps == [] and clock.readings == 2      # the deadline, one look: gone


def test_close_waits_the_documented_time_for_the_writer_once_and_refuses_later_calls():
    timeout = documented(ThreadedSink.close.__doc__, r"most ``timeout`` s \(default (\d+) s\)")
    assert timeout == 60.0
    inner = Calls()
    sink = ThreadedSink(inner)
    joined = []
    real_join = sink._thread.join
    sink._thread.join = lambda t=None: (joined.append(t), real_join(t))
    sink.close()
    assert joined == [timeout] and inner.closed
    inner.closed = False
    sink.close()                                       # a second close does nothing
    assert not inner.closed and joined == [timeout]
    with pytest.raises(RuntimeError, match="Calls is closed"):
        sink.write(1, None)


def test_one_write_reaches_the_writer_without_a_drain_and_options_are_keywords():
    inner = Calls()
    sink = ThreadedSink(inner)                         # batch 1: every block at once
    sink.write(0, None)
    end = time.monotonic() + bound(10)
    while not inner.calls and time.monotonic() < end:
        time.sleep(0.002)
    assert inner.calls == [("write", 0)]
    sink.close()
    with pytest.raises(TypeError):
        ThreadedSink(Calls(), 4)                       # max_blocks and the rest by name only


def test_batches_go_over_whole_and_a_failure_stops_the_rest_of_its_batch():
    inner = Calls(fail_at=2)
    sink = ThreadedSink(inner, batch=5)
    sizes = []
    real = sink._queue.put_nowait
    sink._queue.put_nowait = lambda item: (sizes.append(len(item)), real(item))
    for k in range(5):
        sink.write(k, None)                            # one hand-over of five writes
    with pytest.raises(OSError, match="No space"):
        sink.drain()
    assert sizes == [5]
    assert [c[1] for c in inner.calls] == [0, 1]       # 3 and 4 came in the same batch
    sink.close()
    ok = Calls()
    sink = ThreadedSink(ok, batch=5)
    sizes = []
    real = sink._queue.put_nowait
    sink._queue.put_nowait = lambda item: (sizes.append(len(item)), real(item))
    for k in range(12):
        sink.write(k, None)
    assert sizes == [5, 5]                             # whole batches, two blocks held
    sink.close()
    assert sizes == [5, 5, 2] and [c[1] for c in ok.calls] == list(range(12))
