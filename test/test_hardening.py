"""What a DDS peer may make the rig do: paths under record_root, loopback viewers, no stalls.

No test here ever opens a connection beyond loopback: the node's rerun connect
is replaced by a recorder of attempts wherever a remote target is involved, so
even a broken check could not send a packet off the machine.
"""

import socket
import time

import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from bearing_sim_ros.io import rerun_sink
from bearing_sim_ros.io.recorder import RecorderError, path_under_root
from bearing_sim_ros.io.rerun_sink import RerunError, check_target

from rig_harness import in_process_rig
from timing import bound

pytestmark = pytest.mark.ros
NS = "/bearing_sim"


def set_params(probe, spin, params):
    """Set ``params`` together, as one change (what a peer's single call does)."""
    client = AsyncParameterClient(probe, NS)
    spin(lambda: client.services_are_ready(), timeout=bound(10))
    future = client.set_parameters_atomically(params)
    spin(future.done, timeout=bound(10))
    return [future.result().result]


@pytest.fixture
def no_remote_connects(monkeypatch):
    """Every connection attempt of the rerun sink is recorded and refused, never made."""
    attempts = []

    def refuse(url, timeout=1.0):
        attempts.append(url)
        raise RerunError(f"no rerun viewer at {url} (test: not connected)")

    monkeypatch.setattr(rerun_sink, "_check_reachable", refuse)
    return attempts


def test_runtime_record_paths_stay_under_record_root(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    outside = tmp_path / "outside"
    outside.mkdir()
    (root / "link").symlink_to(outside, target_is_directory=True)
    with in_process_rig(real_time_factor=5.0, record_root=str(root)) as (rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 3)
        for path in (str(outside / "bag"), str(root / ".." / "outside" / "bag"), "../bag",
                     str(root / "link" / "bag"), "link"):
            (result,) = set_params(probe, spin, [Parameter("record_path", value=path)])
            assert not result.successful, path
            assert f"record_root = {str(root)!r}" in result.reason and repr(path) in result.reason
            assert rig.recording is None
        (result,) = set_params(probe, spin, [Parameter("record_path", value="runs/bag")])
        assert not result.successful and "does not exist" in result.reason   # parent missing
        (root / "runs").mkdir()
        (result,) = set_params(probe, spin, [Parameter("record_path", value="runs/bag")])
        assert result.successful, result.reason
        spin(lambda: rig.recording is not None)
        assert rig.recording.recorder.path == root / "runs" / "bag"
        # record_root itself cannot be changed by a peer.
        (result,) = set_params(probe, spin, [Parameter("record_root", value="/")])
        assert not result.successful
    assert list(outside.iterdir()) == []


def test_rerun_targets_a_peer_may_set(tmp_path, no_remote_connects):
    with in_process_rig(real_time_factor=5.0, record_root=str(tmp_path)) as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 3)
        for url in ("rerun+http://10.1.2.3:9876/proxy", "rerun+http://example.com:9876/proxy",
                    "rerun+http://[2001:db8::1]:9876/proxy"):
            (result,) = set_params(probe, spin, [Parameter("rerun", value="connect"),
                                                 Parameter("rerun_target", value=url)])
            assert not result.successful and "is not loopback" in result.reason, url
        (result,) = set_params(probe, spin, [Parameter("rerun", value="save"),
                                             Parameter("rerun_target", value="/tmp/x.rrd")])
        assert not result.successful and "leaves record_root" in result.reason
        (result,) = set_params(probe, spin, [Parameter("rerun_allow_remote", value=True)])
        assert not result.successful                          # read-only
        n = rig.blocks_published
        spin(lambda: rig.blocks_published >= n + 10)
    assert no_remote_connects == []                            # nothing was even tried


def test_a_remote_viewer_needs_the_read_only_switch(tmp_path, no_remote_connects):
    assert check_target("rerun+http://localhost:9876/proxy") == "localhost"
    assert check_target("rerun+http://[::1]:9876/proxy") == "::1"
    with pytest.raises(RerunError, match="not loopback"):
        check_target("rerun+http://127.0.0.1.example.com:9876/proxy")
    assert check_target("rerun+http://10.1.2.3:9876/proxy", allow_remote=True) == "10.1.2.3"
    with in_process_rig(real_time_factor=5.0, rerun="connect", rerun_allow_remote=True,
                        rerun_target="rerun+http://10.1.2.3:9876/proxy") as (
            rig, probe, rec, spin):
        spin(lambda: rig.viewer_error != "", timeout=bound(10))
    # Allowed, so the sink went as far as trying (the fixture refused the connection).
    assert no_remote_connects == ["rerun+http://10.1.2.3:9876/proxy"]


def test_path_under_root_resolves_links_and_dots(tmp_path):
    root = tmp_path / "r"
    (root / "a").mkdir(parents=True)
    assert path_under_root("a/bag", root) == root / "a" / "bag"
    assert path_under_root(str(root / "a" / ".." / "bag"), root) == root / "bag"
    with pytest.raises(RecorderError, match="leaves record_root"):
        path_under_root("a/../../bag", root)


def blackhole():
    """A loopback port whose accept queue is full: connecting hangs until its timeout."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(0)
    port = srv.getsockname()[1]
    fill = []
    for _ in range(3):
        c = socket.socket()
        c.setblocking(False)
        c.connect_ex(("127.0.0.1", port))
        fill.append(c)
    time.sleep(0.2)
    return port, [srv, *fill]


class _Stamps:
    """A sink that notes the wall time (monotonic s) at which each block is handed to it."""

    def __init__(self, times):
        self.times = times

    def write(self, block, out_messages):
        self.times.append(time.monotonic())

    def close(self):
        pass


def test_connecting_to_an_unresponsive_viewer_never_stalls_the_rig():
    """While rerun connect waits out its 1 s timeout, blocks go out on time: no overruns."""
    port, sockets = blackhole()
    try:
        with in_process_rig(real_time_factor=1.0) as (rig, probe, rec, spin):
            accel = rec[f"{NS}/right/accel"]
            spin(lambda: len(accel) >= 25)
            # This machine's own overruns over a second with no viewer at all: what its
            # load makes, whatever the connect does (29 a second under make test-stress).
            base_overruns, base_start = rig.overruns, time.monotonic()
            spin(lambda: time.monotonic() > base_start + 1.0, timeout=bound(10))
            base_rate = (rig.overruns - base_overruns) / (time.monotonic() - base_start)
            # The pacing thread's own hand-over times: how late this thread reads its
            # messages is the executor's, not the rig's.
            arrivals = []
            rig.sinks.append(_Stamps(arrivals))
            n0 = len(accel)
            overruns = rig.overruns
            started = time.monotonic()
            (result,) = set_params(probe, spin, [
                Parameter("rerun", value="connect"),
                Parameter("rerun_target", value=f"rerun+http://127.0.0.1:{port}/proxy")])
            assert result.successful, result.reason
            while rig.viewer_error == "" and time.monotonic() - started < 10:
                before = len(accel)
                spin(lambda: len(accel) > before, timeout=bound(5))
            assert "no rerun viewer" in rig.viewer_error and "timed out" in rig.viewer_error
            waited = time.monotonic() - started
            assert waited >= 0.9                       # the connect really hung for its timeout
            gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
            # 50 blocks/s: a blocked pacing thread would leave a gap of a second, publish
            # nothing while it waits, and overrun some 50 times as it catches up, on top
            # of what the machine's load makes anyway (the baseline above). Each bound
            # sits halfway, so a slow or loaded machine's hiccups cannot trip it.
            assert max(gaps) < min(bound(0.3), 0.6), max(gaps)
            assert len(accel) - n0 >= 0.5 * 50 * waited
            assert rig.overruns - overruns < base_rate * waited + 25, (
                rig.overruns - overruns, base_rate * waited)
    finally:
        for s in sockets:
            s.close()
