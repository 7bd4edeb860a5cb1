"""Recording under fire: kill -9, a full disk, the live node, replay."""

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float64

from bearing_sim_ros import cli
from bearing_sim_ros.io import recorder as rec_mod
from bearing_sim_ros.io.bag import BagError, open_bag
from bearing_sim_ros.io.blocks import decode
from bearing_sim_ros.ros.convert import diagnostic_values

from bag_helpers import wait_for_bag, block_arrays, mcap_messages, rosbags_messages
from conftest import PAPER
from rig_harness import BIN, Recorder, in_process_rig, start_node, stop
from timing import bound, slowness

pytestmark = pytest.mark.ros
NS = "/bearing_sim"


def test_sigkill_costs_at_most_the_last_chunk(tmp_path):
    bag = tmp_path / "killed"
    proc = subprocess.Popen([str(BIN / "bearing-sim"), "simulate", "--config", str(PAPER),
                             "-d", "600", "-q", "--record", str(bag)])
    wait_for_bag(bag, 12e6)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=bound(30))
    size = (bag / "killed_0.mcap").stat().st_size
    via_mcap = mcap_messages(bag)
    via_rosbags = rosbags_messages(bag)
    assert len(via_mcap) == len(via_rosbags) > 1000
    # Everything but the chunk in progress: at most chunk_size (1 MiB) plus one block's worth.
    recorded_bytes = sum(len(m[3].data) * 8 for m in via_mcap
                         if m[1] == "std_msgs/msg/Float64MultiArray")
    assert recorded_bytes > size - 2.5e6
    for topic in ("/bearing_sim/right/accel", "/bearing_sim/left/displacement"):
        t0, seq, _ = block_arrays(via_rosbags, topic)
        assert np.array_equal(seq, np.arange(seq.size))
    b = open_bag(bag)
    assert "never finished" in b.quick_check()
    b.scan()
    assert "no index" in b.cut
    res = subprocess.run([str(BIN / "bag_replay"), str(bag), "--rate", "1000",
                          "--topics", "/bearing_sim/ground_truth", "--delay", "0"],
                         capture_output=True, text=True, timeout=bound(120))
    assert res.returncode == 0, res.stderr
    assert "the recording was cut" in res.stderr


def test_disk_full_is_reported_and_what_was_written_stays_readable(tmp_path, monkeypatch):
    real = os.posix_fallocate
    calls = {"n": 0}

    def fallocate(fd, offset, length):
        calls["n"] += 1
        if calls["n"] > 6:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, offset, length)

    monkeypatch.setattr(rec_mod.os, "posix_fallocate", fallocate)
    bag = tmp_path / "full"
    code = cli.main(["simulate", "--config", str(PAPER), "-d", "5", "-q", "--record", str(bag)])
    assert code == 2
    msgs = rosbags_messages(bag)
    assert msgs
    t0, seq, _ = block_arrays(msgs, "/bearing_sim/right/accel")
    assert np.array_equal(seq, np.arange(seq.size))


def mount_tiny_tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                         capture_output=True)
    return res.returncode == 0


def test_real_full_disk(tmp_path):
    disk = tmp_path / "disk"
    if not mount_tiny_tmpfs(disk, "6m"):
        pytest.skip("cannot mount a tmpfs here (needs root); the simulated ENOSPC test covers it")
    try:
        # The free-space floor off: this is the path of a disk that really fills up.
        res = subprocess.run([str(BIN / "bearing-sim"), "simulate", "--config", str(PAPER),
                              "-d", "10", "-q", "--set", "record_min_free_bytes=0",
                              "--record", str(disk / "bag")],
                             capture_output=True, text=True, timeout=bound(300))
        assert res.returncode == 2
        assert "disk full" in res.stderr and str(disk / "bag") in res.stderr
        msgs = mcap_messages(disk / "bag")
        assert len(msgs) > 100
        assert len(rosbags_messages(disk / "bag")) == len(msgs)
    finally:
        subprocess.run(["umount", "-l", str(disk)])     # lazy: even if a file is left open


def test_recording_stops_cleanly_at_the_free_space_floor(tmp_path):
    """A 24 MB disk and a 16 MB floor: the bag stops, finalised, before the disk is full."""
    disk = tmp_path / "disk"
    if not mount_tiny_tmpfs(disk, "24m"):
        pytest.skip("cannot mount a tmpfs here (needs root); the node test fakes the free space")
    try:
        res = subprocess.run([str(BIN / "bearing-sim"), "simulate", "--config", str(PAPER),
                              "-d", "10", "-q", "--set", "record_min_free_bytes=16000000",
                              "--record", str(disk / "bag")],
                             capture_output=True, text=True, timeout=bound(300))
        assert res.returncode == 2
        assert "below record_min_free_bytes = 16000000" in res.stderr
        assert "finalised" in res.stderr and "Traceback" not in res.stderr
        free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
        assert free > 10_000_000                  # stopped at the floor, not at the end
        bag = open_bag(disk / "bag")
        assert bag.quick_check() == "" and bag.state == "complete"   # finalised, indexed
        assert len(rosbags_messages(disk / "bag")) > 100
    finally:
        subprocess.run(["umount", "-l", str(disk)])     # lazy: even if a file is left open


def test_node_stops_recording_at_the_floor_and_reports_it(tmp_path, monkeypatch):
    free = {"bytes": 10**12}
    monkeypatch.setattr(rec_mod, "free_bytes", lambda path: free["bytes"])
    bag = tmp_path / "bag"
    with in_process_rig(real_time_factor=5.0, record_path=str(bag),
                        record_min_free_bytes=5 * 10**8) as (rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 30)
        assert rig.recording is not None
        free["bytes"] = 4 * 10**8                  # the disk fills up from elsewhere
        spin(lambda: rig.recording is None, timeout=bound(20))
        assert "below record_min_free_bytes = 500000000" in rig.recording_error
        n = rig.blocks_published
        spin(lambda: rig.blocks_published >= n + 20)    # the rig streams on
        rig.publish_diagnostics()
        spin(lambda: rec["/diagnostics"] and "below record_min_free_bytes" in
             diagnostic_values(rec["/diagnostics"][-1].status[0])["recording"])
        values = diagnostic_values(rec["/diagnostics"][-1].status[0])
        assert values["record_min_free_bytes"] == "500000000"
    b = open_bag(bag)
    assert b.quick_check() == "" and b.state == "complete"


def test_node_recording_equals_cli_recording(tmp_path):
    bag = tmp_path / "live"
    with in_process_rig(real_time_factor=5.0, record_path=str(bag), publish_clock=True) as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 40)
        rig.stop_recording()
    # The recording began with the first block, so it holds as many blocks as it has
    # accelerometer messages.
    blocks = sum(1 for x in open_bag(bag).messages() if x.topic == f"{NS}/right/accel")
    cli_bag = tmp_path / "offline"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", str(blocks * 0.02), "-q",
                     "--set", "publish_clock=true", "--record", str(cli_bag)]) == 0
    live = [(x.topic, x.type, x.log_time, x.data) for x in open_bag(bag).messages()]
    offline = [(x.topic, x.type, x.log_time, x.data) for x in open_bag(cli_bag).messages()]
    assert len(live) == len(offline) > 40 * 15
    assert live == offline


def test_node_recording_with_runtime_changes_regenerates_bit_identical(tmp_path):
    from rclpy.parameter_client import AsyncParameterClient

    bag = tmp_path / "live"
    with in_process_rig(real_time_factor=5.0, fault__type="none", speed__max_acceleration=400.0,
                        sensor__noise_stddev=0.3, record_root=str(tmp_path)) as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 5)
        client = AsyncParameterClient(probe, NS)
        spin(client.services_are_ready, timeout=bound(10))
        future = client.set_parameters([Parameter("record_path", value=str(bag))])
        spin(future.done)
        assert future.result().results[0].successful
        start = rig.blocks_published
        pub = probe.create_publisher(Float64, f"{NS}/speed_cmd", 10)
        spin(lambda: rig.blocks_published >= start + 10)
        pub.publish(Float64(data=350.0))
        spin(lambda: rig.session.ramp.target == 350.0)
        spin(lambda: rig.blocks_published >= start + 20)
        future = client.set_parameters([Parameter("fault.type", value="inner"),
                                        Parameter("sensor.noise_stddev", value=0.1)])
        spin(future.done)
        spin(lambda: rig.blocks_published >= start + 40)
        future = client.set_parameters([Parameter("record_path", value="")])
        spin(future.done)
    b = open_bag(bag)
    live = [(x.topic, x.log_time, x.data) for x in b.messages()]
    assert int(b.metadata["start_sample"]) > 0
    kinds = [e["kind"] for e in b.events]
    # The parameter service sets one parameter at a time: one config event each.
    assert kinds[0] == "speed" and set(kinds[1:]) == {"config"} and len(kinds) >= 2
    out = tmp_path / "again"
    assert cli.main(["regenerate", str(bag), str(out)]) == 0
    again = [(x.topic, x.log_time, x.data) for x in open_bag(out).messages()]
    assert live == again


def test_node_keeps_streaming_when_the_record_path_is_bad(tmp_path):
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "file").write_text("x")
    with in_process_rig(real_time_factor=5.0, record_path=str(tmp_path / "nope" / "bag")) as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 10)
        assert rig.recording is None and "does not exist" in rig.recording_error
        from rclpy.parameter_client import AsyncParameterClient
        client = AsyncParameterClient(probe, NS)
        spin(client.services_are_ready, timeout=bound(10))
        future = client.set_parameters([Parameter("record_path", value=str(tmp_path / "taken"))])
        spin(future.done)
        result = future.result().results[0]
        assert not result.successful and str(tmp_path / "taken") in result.reason
        n = rig.blocks_published
        spin(lambda: rig.blocks_published >= n + 10)
    assert (tmp_path / "taken" / "file").read_text() == "x"


def test_node_survives_a_full_disk(tmp_path):
    disk = tmp_path / "disk"
    if not mount_tiny_tmpfs(disk, "4m"):
        pytest.skip("cannot mount a tmpfs here (needs root)")
    try:
        # The floor off: the disk really fills up.
        with in_process_rig(real_time_factor=5.0, record_path=str(disk / "bag"),
                            record_min_free_bytes=0) as (rig, probe, rec, spin):
            spin(lambda: rig.recording_error != "", timeout=bound(60))
            assert "disk full" in rig.recording_error
            n = rig.blocks_published
            spin(lambda: rig.blocks_published >= n + 20)       # still streaming
            seqs = [decode(x).seq for x in rec[f"{NS}/right/accel"]]
            assert seqs == list(range(len(seqs)))
        assert len(mcap_messages(disk / "bag")) > 50
    finally:
        subprocess.run(["umount", "-l", str(disk)])     # lazy: even if a file is left open


def test_replay_round_trip_is_indistinguishable(tmp_path):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    bag = tmp_path / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--record",
                     str(bag)]) == 0
    recorded = {}
    for x in rosbags_messages(bag):
        recorded.setdefault(x[0], []).append(x[3])
    ctx = Context()
    rclpy.init(context=ctx)
    node = Node("probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got = Recorder(node)
    # A reliable publisher keeps only its last few messages for a reader that lags: the
    # in-process reader must keep up, so the bag plays at four times real time on a
    # machine like the development VM, slower on a slower or busier one.
    proc = subprocess.Popen([str(BIN / "bag_replay"), str(bag), "--rate",
                             f"{4.0 / slowness():.3f}", "--clock", "--delay",
                             f"{bound(5):.1f}"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        end = time.monotonic() + bound(60)
        while proc.poll() is None and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        # Then until nothing more arrives for a second (what is still in flight).
        quiet = time.monotonic() + 1.0
        while time.monotonic() < min(quiet, end + bound(10)):
            before = sum(len(v) for v in got.messages.values())
            ex.spin_once(timeout_sec=0.05)
            if sum(len(v) for v in got.messages.values()) > before:
                quiet = time.monotonic() + 1.0
        out = proc.communicate(timeout=bound(30))[0]
    finally:
        if proc.poll() is None:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    assert proc.returncode == 0, out
    for topic in ("/bearing_sim/right/accel", "/bearing_sim/left/velocity"):
        live = [decode(x) for x in got[topic]]
        rec = recorded[topic]
        assert len(live) == len(rec) == 50
        for a, b in zip(live, rec):
            assert a.seq == int(b.data[2]) and np.array_equal(a.samples.ravel(),
                                                              np.asarray(b.data[4:]))
    assert len(got[f"{NS}/right/imu"]) == len(recorded[f"{NS}/right/imu"])
    clocks = [c.clock.sec + 1e-9 * c.clock.nanosec for c in got["/clock"]]
    assert clocks and clocks[-1] == pytest.approx(1.0)


@pytest.mark.parametrize("make,message", [
    (lambda d: (d / "x.mcap").write_bytes(b"not an mcap at all"), "bad magic"),
    (lambda d: (d / "metadata.yaml").write_text("{{{"), "not a rosbag2 metadata file"),
    (lambda d: None, "not a bag directory"),
])
def test_replay_of_corrupt_bags_is_a_clear_error(tmp_path, make, message):
    d = tmp_path / "bad"
    d.mkdir()
    make(d)
    res = subprocess.run([str(BIN / "bag_replay"), str(d)], capture_output=True, text=True,
                         timeout=bound(60))
    assert res.returncode == 2
    assert message in res.stderr and "Traceback" not in res.stderr


def test_truncated_bag_replays_its_intact_part(tmp_path):
    bag = tmp_path / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "2", "-q", "--record",
                     str(bag), "--set", "record_chunk_size=200000"]) == 0
    f = bag / "bag_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    b = open_bag(bag)
    assert "truncated" in b.quick_check()
    n = b.scan()
    assert n > 100 and "damaged after" in b.cut
    with pytest.raises(BagError, match="truncated before its first message"):
        f.write_bytes(data[:200])
        open_bag(bag).scan()


def test_a_kill_at_any_point_of_a_commit_leaves_a_readable_bag(tmp_path, monkeypatch):
    """A SIGKILL can cut a pwrite short between two pages. Freeze the file after each write
    of one chunk's commit, and at page boundaries inside each, and read every frozen state with the readers users
    have (mcap, rosbags, this package's): each holds every message committed before it.
    (Before, the chunk went over the trailer in one 1 MB write: a kill inside it left a
    file that neither mcap nor rosbags could open; test_sigkill_... hit it now and then.)
    The first state, right after the new trailer, is the one rosbags cannot read."""
    import shutil

    from bearing_sim_ros.io.recorder import BagRecorder, RecordingSink, recording_metadata
    from bearing_sim_ros.rig.frontend import Rig

    cfg = __import__("conftest").paper_config()
    bag = tmp_path / "bag"
    sink = RecordingSink(BagRecorder(bag, recording_metadata(cfg, source="t", node=NS)))
    rig = Rig(cfg)
    mcap = bag / "bag_0.mcap"
    frozen = []                     # (messages committed before, file bytes)
    real = rec_mod._pwrite_all
    state = {"armed": False, "writes": 0}
    PAGE = rec_mod.PAGE

    def pwrite_all(fd, view, offset):
        if state["armed"]:
            # A kill cuts a write only between two pages: at the first, the middle and
            # the last page boundary inside this write, and right after it.
            inside = range(offset // PAGE * PAGE + PAGE, offset + len(view), PAGE)
            done = offset
            for cut in sorted({*inside[:1], *inside[len(inside) // 2:][:1], *inside[-1:]}):
                real(fd, view[done - offset:cut - offset], done)
                done = cut
                frozen.append(mcap.read_bytes())
            real(fd, view[done - offset:], done)
            frozen.append(mcap.read_bytes())
            state["writes"] += 1
        else:
            real(fd, view, offset)

    monkeypatch.setattr(rec_mod, "_pwrite_all", pwrite_all)
    commits = 0
    while commits < 3:              # three chunks committed, then one commit watched
        rig_block, messages = rig.step()
        sink.write(rig_block, messages)
        stream = sink.recorder.current.stream
        commits = stream.committed // (1 << 20)
    before = sum(sink.recorder.counts.values())
    state["armed"] = True
    while not frozen:
        rig_block, messages = rig.step()
        sink.write(rig_block, messages)
    state["armed"] = False
    assert state["writes"] == 5 and len(frozen) >= 8    # the commit's five writes, cut
    good = mcap_messages(bag)                           # the live file after the commit
    counts = []
    for k, data in enumerate(frozen):
        copy = tmp_path / f"frozen{k}"
        shutil.copytree(bag, copy)
        (copy / "bag_0.mcap").write_bytes(data)
        via_mcap = mcap_messages(copy)
        # All but the chunk in the writer (about ten blocks of 15 messages) and this one.
        assert len(via_mcap) >= before - 15 * 24, k
        counts.append(len(via_mcap))
        if k == 0:
            # Between the first two writes (9 and 50 bytes, microseconds apart) the old
            # trailer still sits before the new one, and rosbags, which reads every
            # record up to the last footer, stops at its magic. The one such moment.
            with pytest.raises(OSError):
                rosbags_messages(copy)
        else:
            assert len(rosbags_messages(copy)) == len(via_mcap), k
        assert [m[2] for m in via_mcap] == [m[2] for m in good[:len(via_mcap)]], k
        b = open_bag(copy)
        assert b.scan() == len(via_mcap) and not b.damage, (k, b.damage)
    assert counts[-1] == len(good) > counts[0]          # the last state has the new chunk
    sink.close()
