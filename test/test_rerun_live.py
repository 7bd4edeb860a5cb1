"""The served dashboard as a user meets it: a viewer connects late and gets it.

Each test starts the real executable (or the CLI), waits 10 s after the sink says it
is serving, and connects as a viewer would: the web viewer's page over HTTP, and a
gRPC client (``rerun download``, which subscribes to the server's stream like a
viewer and saves what it receives) that must get the dashboard's blueprint and the
blocks of the last second before it connected. A rig killed with SIGKILL must leave
no server behind.
"""

import os
import signal
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from bearing_sim_ros.io.rerun_server import rerun_cli

from rig_harness import BIN, PAPER, Recorder, default_sigint, probe_node, start_node, stop
from test_rerun import free_port
from timing import bound

pytestmark = pytest.mark.ros

SETTLE_S = 10.0        # the wait after the sink reports ready


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """The rig compiled in process first (a no-op with the ahead-of-time twins), so a node
    on numba's JIT with a cold cache does not spend the test's waits compiling."""
    from bearing_sim_ros import Rig, load_config

    Rig(load_config(PAPER)).warm_up()
NS = "/bearing_sim"


class Lines:
    """A child's output, read line by line on a thread (so a test can wait on a line)."""

    def __init__(self, proc):
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self._thread.start()

    def _read(self, stream):
        for line in stream:
            self.lines.append(line)

    def wait_for(self, text, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(text in line for line in self.lines):
                return
            time.sleep(0.05)
        raise AssertionError(f"no line with {text!r} within {timeout:.0f} s:\n{self.text}")

    @property
    def text(self):
        return "".join(self.lines)


def servers_on(port):
    """PIDs of rerun processes serving ``port`` (read from /proc, as ps would)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().split(")")[-1].split()[0]
        except OSError:
            continue
        if state != "Z" and argv and argv[0].endswith(b"rerun") and b"--port" in argv \
                and argv[argv.index(b"--port") + 1] == str(port).encode():
            found.append(int(entry.name))
    return found


def connect_as_viewer(grpc_port, web_port, out_dir):
    """Fetch the web viewer's page, then receive the stream as a viewer for 3 s.

    Returns (the page's HTML, the path of the .rrd of what the viewer received).
    """
    with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=bound(10)) as page:
        assert page.status == 200
        html = page.read().decode("utf-8", "replace")
    out_dir.mkdir()
    viewer = subprocess.Popen([rerun_cli(), "download",
                               f"rerun+http://127.0.0.1:{grpc_port}/proxy", "-o", str(out_dir)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    rrd = out_dir / "output.rrd"
    end = time.monotonic() + bound(20)
    while time.monotonic() < end and not (rrd.exists() and rrd.stat().st_size > 1e6):
        time.sleep(0.1)
    time.sleep(3.0)                          # and the live stream for a while
    viewer.terminate()
    viewer.communicate(timeout=bound(10))
    assert rrd.exists(), "the viewer received nothing"
    return html, rrd


def check_dashboard(rrd, last_t0, block_s=0.02):
    """The blueprint is there, and the blocks up to ``last_t0`` for at least 1 s before it.

    ``last_t0`` is the start time of the last block the rig had published when the
    viewer connected, as a ROS subscriber saw it (or the run's end, for the CLI).
    """
    import rerun as rr

    printed = subprocess.run([rerun_cli(), "rrd", "print", str(rrd)], capture_output=True,
                             text=True, timeout=bound(60)).stdout
    assert "Blueprint" in printed and "/viewport" in printed, printed[:2000]
    assert printed.count("ViewBlueprint:display_name") >= 10         # the dashboard's views
    server = rr.server.Server(datasets={"d": [str(rrd)]})
    client = server.client()
    dataset = client.get_dataset("d").filter_contents(["/shaft/speed",
                                                      "/signals/right/accel"])
    table = dataset.reader(index="sim_time").to_arrow_table()
    del dataset, client, server
    times = table.column("sim_time").to_numpy().astype("int64") * 1e-9
    speed = table.column("/shaft/speed:Scalars:scalars").to_pylist()
    block_ends = sorted({round(t, 6) for t, s in zip(times, speed) if s is not None})
    wanted = [round(last_t0 + block_s - k * block_s, 6) for k in range(int(1.0 / block_s) + 1)]
    missing = sorted(set(wanted) - set(block_ends))
    assert not missing, (missing[:5], block_ends[-5:])
    accel = [t for t, a in zip(times, table.column("/signals/right/accel:Scalars:scalars")
                               .to_pylist()) if a is not None]
    assert min(accel) <= last_t0 - 1.0 and max(accel) >= last_t0, (min(accel), max(accel))
    return block_ends


def assert_clean_log(text):
    bad = [line for line in text.splitlines()
           if "ERROR" in line or "Traceback" in line]
    assert not bad, bad


def settle(spin):
    """Wait SETTLE_S while taking the rig's messages, so the probe's last block is current."""
    end = time.monotonic() + SETTLE_S
    spin(lambda: time.monotonic() >= end, timeout=SETTLE_S + bound(10))


def last_block_t0(rec):
    from bearing_sim_ros.io.blocks import decode

    return decode(rec[f"{NS}/right/accel"][-1]).t0


def test_the_node_serves_a_late_viewer_for_as_long_as_it_runs(tmp_path):
    grpc, web = free_port(), free_port()
    with probe_node() as (node, spin):
        rec = Recorder(node, prefix=NS)
        proc = start_node("--params-file", str(PAPER), "-p", "rerun:=serve", "-p",
                          f"rerun_port:={grpc}", "-p", f"rerun_web_port:={web}")
        try:
            out = Lines(proc)
            out.wait_for("rerun serve: rerun+http://127.0.0.1", bound(60))
            settle(spin)
            connected_at = last_block_t0(rec)
            assert servers_on(grpc), "the server is gone"
            html, rrd = connect_as_viewer(grpc, web, tmp_path / "viewer")
            assert "<html" in html.lower() and "rerun" in html.lower()
            check_dashboard(rrd, connected_at)
            assert proc.poll() is None
        finally:
            code, _ = stop(proc, signal.SIGINT)
    assert code == 0, out.text
    assert_clean_log(out.text)
    assert not servers_on(grpc)


def test_a_runtime_switch_to_serve_lives_on_and_a_sigkill_leaves_no_server(tmp_path):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    grpc, web = free_port(), free_port()
    with probe_node() as (node, spin):
        rec = Recorder(node, prefix=NS)
        proc = start_node("--params-file", str(PAPER), "-p", f"rerun_port:={grpc}", "-p",
                          f"rerun_web_port:={web}")
        try:
            out = Lines(proc)
            client = AsyncParameterClient(node, NS)
            spin(client.services_are_ready, timeout=bound(60))
            spin(lambda: rec[f"{NS}/right/accel"])
            future = client.set_parameters([Parameter("rerun", value="serve")])
            spin(future.done)
            assert future.result().results[0].successful
            out.wait_for("rerun serve: rerun+http://127.0.0.1", bound(60))
            settle(spin)
            connected_at = last_block_t0(rec)
            assert servers_on(grpc), "the server is gone"
            _, rrd = connect_as_viewer(grpc, web, tmp_path / "viewer")
            check_dashboard(rrd, connected_at)
            assert_clean_log(out.text)
            proc.kill()
            proc.wait(timeout=bound(10))
            time.sleep(2.0)
            assert not servers_on(grpc), "a rerun server outlived the rig's SIGKILL"
        finally:
            stop(proc, signal.SIGKILL)


def test_bearing_sim_simulate_serves_a_late_viewer(tmp_path):
    grpc, web = free_port(), free_port()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([str(BIN / "bearing-sim"), "simulate", "--config", str(PAPER),
                             "--duration", "2", "-q", "--rerun", "serve", "--rerun-port",
                             str(grpc), "--rerun-web-port", str(web)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, preexec_fn=default_sigint)
    try:
        out = Lines(proc)
        out.wait_for("rerun: serving on", bound(60))
        out.wait_for("still serving", bound(60))
        time.sleep(SETTLE_S)
        html, rrd = connect_as_viewer(grpc, web, tmp_path / "viewer")
        assert "<html" in html.lower()
        ends = check_dashboard(rrd, 2.0 - 0.02)
        assert ends[-1] == pytest.approx(2.0)
    finally:
        code, _ = stop(proc, signal.SIGINT)
    assert code == 0, out.text
    assert "Traceback" not in out.text and "ERROR" not in out.text, out.text
    assert not servers_on(grpc)


def test_a_server_that_dies_is_said_once_and_the_rig_streams_on(capfd):
    from rig_harness import in_process_rig

    with in_process_rig(real_time_factor=5.0, rerun="serve", rerun_port=free_port()) as (
            rig, probe, rec, spin):
        spin(lambda: rig.viewer is not None and rig.blocks_published >= 10)
        server = rig.viewer.inner._server
        os.kill(server.pid, signal.SIGKILL)
        spin(lambda: rig.viewer is None)
        n = rig.blocks_published
        spin(lambda: rig.blocks_published >= n + 50)          # streaming on, without it
        assert rig.integrator_error == ""
        assert rig.viewer_error == (f"the rerun server on 127.0.0.1:{server.port} stopped "
                                    "(killed by SIGKILL)")
        spin(lambda: any(s.name.endswith(": rig") and any(
            kv.key == "rerun" and kv.value.startswith("failed: the rerun server")
            for kv in s.values) for m in rec["/diagnostics"] for s in m.status))
    err = capfd.readouterr()
    lines = [line for line in (err.out + err.err).splitlines() if "rerun" in line.lower()]
    said = [line for line in lines if "stopped" in line]
    assert len(said) == 1 and "[WARN]" in said[0], lines
    assert not [line for line in lines if "ERROR" in line], lines
