"""The real ``bearing_sim_node`` executable, as a user starts it."""

import signal
import time

import pytest

from bearing_sim_ros.io.blocks import decode

from rig_harness import PAPER, Recorder, probe_node, start_node, stop
from timing import bound, slowness

pytestmark = pytest.mark.ros


@pytest.fixture
def probe():
    with probe_node() as (node, spin):
        yield node, spin


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_executable_streams_in_namespace_and_exits_cleanly(probe, sig):
    node, spin = probe
    rec = Recorder(node, prefix="/rig2/bearing_sim")
    proc = start_node("--params-file", str(PAPER), "-r", "__ns:=/rig2", "-p",
                      "publish_clock:=true")
    try:
        spin(lambda: len(rec["/rig2/bearing_sim/right/accel"]) >= 100
             and rec["/rig2/bearing_sim/ground_truth"] and rec["/diagnostics"])
        wall = time.monotonic()
        first = decode(rec["/rig2/bearing_sim/right/accel"][-1]).t0
        spin(lambda: decode(rec["/rig2/bearing_sim/right/accel"][-1]).t0 >= first + 2.0)
        rate = 2.0 / (time.monotonic() - wall)
    finally:
        code, out = stop(proc, sig)
    assert code == 0, out
    for topic in ("left/accel", "left/velocity", "left/displacement", "right/velocity",
                  "right/displacement", "left/imu", "right/imu", "shaft/joint_state"):
        assert rec[f"/rig2/bearing_sim/{topic}"], topic
    assert rec["/clock"]
    seqs = [decode(m).seq for m in rec["/rig2/bearing_sim/right/accel"]]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    # Paced in real time: never ahead of it. How far a busy machine falls behind is the
    # benchmarks' to measure (bench_node.py), so the lower bound only scales with it.
    assert 0.5 / slowness() < rate < 1.2
    assert "Traceback" not in out


@pytest.mark.parametrize("text,message", [
    ("/**:\n  ros__parameters:\n    rotor:\n      disk_mas: 3.0\n",
     "unknown key 'rotor.disk_mas'; did you mean 'rotor.disk_mass'"),
    ("/**:\n  ros__parameters:\n    bearing:\n      clearance: -1.0e-6\n",
     "bearing.clearance = -1e-06: must be >= 0 m"),
    ("/**:\n  ros__parameters:\n    fault:\n      type: crack\n",
     "fault.type = 'crack': one of none, inner, outer, ball"),
    ("/**:\n  ros__parameters:\n    rotor: {disk_mass: 3\n", "bearing_sim: error:"),
    # Valid values the integrator cannot step: refused before the rig starts.
    ("/**:\n  ros__parameters:\n    rotor: {shaft_stiffness: 1.0e+12}\n",
     "largest stable sampling.max_step is 5.06e-06 s"),
    ("/**:\n  ros__parameters:\n    bearing: {contact_stiffness: 1000.0}\n",
     "bearing.contact_stiffness = 1000.0: too soft to carry the static load"),
])
def test_bad_params_file_exits_2_with_message(tmp_path, text, message):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    proc = start_node("--params-file", str(p))
    out, _ = proc.communicate(timeout=bound(60))
    assert proc.returncode == 2, out
    assert message in out
    assert "Traceback" not in out
    assert len([line for line in out.splitlines() if "error" in line]) == 1, out


def test_integer_for_double_in_params_file_is_accepted(tmp_path, probe):
    node, spin = probe
    rec = Recorder(node)
    p = tmp_path / "ints.yaml"
    p.write_text("/**:\n  ros__parameters:\n    rotor: {eccentricity: 0, disk_mass: 32}\n"
                 "    speed: {initial: 250}\n")
    proc = start_node("--params-file", str(p))
    try:
        spin(lambda: rec["/bearing_sim/shaft/joint_state"])
    finally:
        code, out = stop(proc)
    assert code == 0, out
    assert rec["/bearing_sim/shaft/joint_state"][0].velocity[0] == 250.0
