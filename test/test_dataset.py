"""`bearing-sim dataset`: designs, determinism, resume, failures, splits, formats, clusters."""

import json
import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from rig_harness import default_sigint

from bearing_sim_ros.rig.config import loads
from bearing_sim_ros.datasets.design import DesignError, load_design, loads_design
from bearing_sim_ros.datasets.engine import cluster, run_design
from bearing_sim_ros.datasets.writers import G
from bearing_sim_ros.physics.kinematics import characteristic_frequencies
from bearing_sim_ros.rig.session import Session

from conftest import ROOT
from timing import bound

BIN = Path(sys.executable).parent
TINY = """
base: {root}/config/paper_jis6306.yaml
duration: 0.2
seed: 7
repeats: 2
channels: [right/accel, left/accel, shaft/speed]
grid:
  fault.type: [none, inner, outer, ball]
random:
  sensor.noise_stddev: {{uniform: [0.01, 0.1]}}
  fault.diameter: {{loguniform: [2.0e-4, 6.0e-4]}}
split: {{fractions: {{train: 0.5, test: 0.5}}}}
"""


def write_design(tmp_path, text, name="design.yaml"):
    p = tmp_path / name
    p.write_text(text.format(root=ROOT))
    return p


def run_files(out):
    """File name -> bytes of every run file."""
    return {p.name: p.read_bytes() for p in sorted((Path(out) / "runs").glob("*.npz"))}


def manifest(out):
    return pq.read_table(Path(out) / "manifest.parquet").to_pylist()


def leftovers(out):
    """Anything partial: temporary names or spool directories."""
    return [p for p in Path(out).rglob("*") if ".partial" in p.name or p.name.startswith(
        (".spool", ".tmp"))]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny design made with 2 workers: (design path, output dir)."""
    tmp = tmp_path_factory.mktemp("ref")
    path = write_design(tmp, TINY)
    out = tmp / "out"
    summary = run_design(load_design(path), out, workers=2, progress=False)
    assert (summary.runs, summary.ok, summary.failed) == (8, 8, 0)
    return path, out


def test_same_design_same_bytes_whatever_the_worker_count(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "one"
    run_design(load_design(path), out, workers=1, progress=False)
    assert run_files(out) == run_files(ref)
    assert len(run_files(ref)) == 8
    assert manifest(out) == manifest(ref)
    assert leftovers(ref) == [] and leftovers(out) == []


def test_manifest_labels_and_truth_equal_each_runs_own(reference):
    path, out = reference
    rows = manifest(out)
    assert [r["run_id"] for r in rows] == [f"{i:05d}" for i in range(8)]
    for row in rows:
        with np.load(out / row["file"]) as z:
            cfg = loads(str(z["config"]))
            assert set(z.files) == {"t", "right/accel", "left/accel", "shaft/speed", "config",
                                    "version", "run_id"}
            assert z["right/accel"].shape == (9600, 2) and z["t"][-1] == pytest.approx(
                9599 / 48000)
        assert row["label"] == cfg.fault.type == row["fault.type"]
        assert row["sensor.noise_stddev"] == cfg.sensor.noise_stddev
        assert row["seed"] == cfg.sensor.seed == row["sensor.seed"]
        b = cfg.bearing
        f = characteristic_frequencies(cfg.speed.initial, b.pitch_diameter, b.ball_diameter,
                                       b.ball_count, b.contact_angle)
        assert (row["f_r_hz"], row["ftf_hz"], row["bpfo_hz"], row["bpfi_hz"],
                row["two_bsf_hz"]) == (f.shaft, f.ftf, f.bpfo, f.bpfi, f.two_bsf)
        assert row["status"] == "ok" and row["error"] == ""
        import hashlib
        assert row["sha256"] == hashlib.sha256((out / row["file"]).read_bytes()).hexdigest()
    # The outer runs got the load-zone default, so every fault strikes.
    assert all(r["load_zone_fraction"] > 0 for r in rows if r["label"] != "none")
    with open(out / "manifest.csv") as fh:
        header = fh.readline().strip().replace('"', "").split(",")
    assert header[:8] == ["run_id", "file", "status", "error", "split", "seed", "sha256",
                          "label"]
    for col in ("f_r_hz", "ftf_hz", "bpfo_hz", "bpfi_hz", "two_bsf_hz", "fault.type",
                "sensor.noise_stddev", "fault.diameter"):
        assert col in header


def test_a_run_is_the_session_it_describes(reference):
    """A dataset file holds exactly what a Session with the run's config produces."""
    path, out = reference
    row = manifest(out)[5]
    with np.load(out / row["file"]) as z:
        cfg = loads(str(z["config"]))
        session = Session(cfg)
        blocks = [session.advance() for _ in range(10)]
        assert np.array_equal(z["right/accel"], np.concatenate([b["right/accel"] for b in blocks]))


def test_resume_after_the_client_is_killed(reference, tmp_path):
    """SIGKILL the client halfway; the rerun skips what is done and ends bit-identical."""
    path, ref = reference
    out = tmp_path / "killed"
    import psutil

    proc = subprocess.Popen([str(BIN / "bearing-sim"), "dataset", str(path), "--out", str(out),
                             "-j", "1", "-q"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    end = time.monotonic() + bound(120)
    while len(list((out / "runs").glob("*.json"))) < 3:
        assert proc.poll() is None and time.monotonic() < end, "no progress before the kill"
        time.sleep(0.02)
    children = psutil.Process(proc.pid).children(recursive=True)
    proc.kill()
    proc.wait()
    # The orphaned worker may finish the run it holds (atomically) or die; wait for it.
    _, alive = psutil.wait_procs(children, timeout=bound(60))
    for p in alive:
        p.kill()
    done_before = {p.stem for p in (out / "runs").glob("*.json")}
    assert 3 <= len(done_before) < 8
    assert not (out / "manifest.csv").exists()
    # A worker killed mid-write (its nanny stops it when the client dies) leaves at most
    # its hidden ".partial" files, never a half-written file under a final name: a run
    # counts as done by its .json, renamed into place last. The resume removes them.
    partial = [p for p in (out / "runs").iterdir() if ".partial" in p.name]
    assert all(p.name.startswith(".") for p in partial) and len(partial) <= 2, partial
    summary = run_design(load_design(path), out, workers=1, progress=False)
    assert summary.skipped == len(done_before) and summary.ok == 8
    assert run_files(out) == run_files(ref)
    assert leftovers(out) == []
    # A damaged file is made again, not trusted.
    victim = out / "runs" / "00002.npz"
    victim.write_bytes(victim.read_bytes()[:-10])
    summary = run_design(load_design(path), out, workers=1, progress=False)
    assert summary.skipped == 7 and run_files(out) == run_files(ref)


def test_a_failing_run_is_recorded_and_the_others_go_on(tmp_path):
    path = write_design(tmp_path, """
base: {root}/config/paper_jis6306.yaml
duration: 0.1
grid:
  speed.initial: [1000.0]
  rotor.eccentricity: [1.0e-5, 1.0e-3]
""")
    res = subprocess.run([str(BIN / "bearing-sim"), "dataset", str(path), "--out",
                          str(tmp_path / "out"), "-j", "1", "-q"], capture_output=True, text=True,
                         timeout=bound(300))
    assert res.returncode == 1, res.stderr
    assert "1 runs failed" in res.stderr and "Traceback" not in res.stderr
    rows = manifest(tmp_path / "out")
    assert [r["status"] for r in rows] == ["ok", "failed"]
    assert rows[1]["error"].startswith("IntegratorError: integration diverged")
    assert rows[1]["sha256"] == "" and not (tmp_path / "out" / rows[1]["file"]).exists()
    assert (tmp_path / "out" / rows[0]["file"]).exists()


def test_splits_keep_every_condition_in_one_split(tmp_path):
    grid = """
base: {root}/config/cwru_6205_de_12k.yaml
duration: 0.1
seed: 3
repeats: 3
grid:
  fault.type: [none, inner, outer, ball]
  speed.initial: [188.18, 185.4, 183.3, 181.16]
random:
  sensor.noise_stddev: {{uniform: [0.01, 0.1]}}
"""
    fr = load_design(write_design(tmp_path, grid + "split: {{fractions: {{train: 0.6, val: 0.2, "
                                  "test: 0.2}}}}\n", "fr.yaml"))
    by = load_design(write_design(tmp_path, grid + "split: {{by: speed.initial, test: [181.16], "
                                  "val: [183.3]}}\n", "by.yaml"))
    for design in (fr, by):
        assert len(design.runs) == 48
        splits = {}
        for run in design.runs:
            key = json.dumps(run.condition, sort_keys=True)
            splits.setdefault(key, set()).add(run.split)
        assert all(len(s) == 1 for s in splits.values())        # no condition leaks
        assert {r.split for r in design.runs} == {"train", "val", "test"}
        # Repeats differ in what they drew, so the leak would be real.
        seeds = {r.overrides["sensor.seed"] for r in design.runs}
        assert len(seeds) == 48
    for run in by.runs:
        speed = run.condition["speed.initial"]
        assert run.split == {181.16: "test", 183.3: "val"}.get(speed, "train")


def test_adding_runs_never_changes_the_existing_ones(tmp_path):
    """More values of a grid key, and more repeats: every existing run draws the same."""
    grid = "fault.type: [none, inner, outer, ball]"
    two = load_design(write_design(tmp_path, TINY.replace(
        grid, grid + "\n  speed.initial: [300.0]"), "a.yaml"))
    bigger = load_design(write_design(tmp_path, TINY.replace("repeats: 2", "repeats: 3").replace(
        grid, "fault.type: [ball, none, inner, outer]\n  speed.initial: [250.0, 300.0]"),
        "b.yaml"))
    assert len(bigger.runs) == 24
    drawn = {(json.dumps(r.condition, sort_keys=True), r.repeat): r.overrides
             for r in bigger.runs}
    for r in two.runs:
        assert drawn[(json.dumps(r.condition, sort_keys=True), r.repeat)] == r.overrides


def test_mat_files_read_back_in_the_cwru_layout(tmp_path):
    from scipy.io import loadmat

    path = write_design(tmp_path, """
base: {root}/config/cwru_6205_de_12k.yaml
duration: 0.24
format: mat
grid:
  fault.type: [inner]
  speed.initial: [188.18]
""")
    out = tmp_path / "out"
    assert run_design(load_design(path), out, workers=1, progress=False).ok == 1
    m = loadmat(out / "runs" / "00000.mat")
    assert sorted(k for k in m if not k.startswith("__")) == ["X000RPM", "X000_DE_time",
                                                             "X000_FE_time"]
    assert m["X000RPM"][0, 0] == pytest.approx(188.18 * 60 / (2 * math.pi))
    de, fe = m["X000_DE_time"], m["X000_FE_time"]
    assert de.shape == fe.shape == (2880, 1)            # 12 kHz, 0.24 s, columns as CWRU's
    row = manifest(out)[0]
    cfg = loads((ROOT / "config" / "cwru_6205_de_12k.yaml").read_text()).with_overrides(
        {"fault.type": "inner", "speed.initial": 188.18, "sensor.seed": row["seed"]})
    session = Session(cfg)
    blocks = [session.advance() for _ in range(2880 // cfg.sampling.block_size)]
    right = np.concatenate([b["right/accel"] for b in blocks])[:, 1]
    left = np.concatenate([b["left/accel"] for b in blocks])[:, 1]
    assert G == 9.80665                     # standard gravity: CWRU's files are in g
    assert np.array_equal(de[:, 0], right / 9.80665)
    assert np.array_equal(fe[:, 0], left / 9.80665)
    assert b"bearing_sim_ros" in m["__header__"]


@pytest.mark.parametrize("text,message", [
    ("duration: 1\n", "base: required"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: -1\n", "duration: -1 must be finite"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\ngrid: {{fault.diamter: [1]}}\n",
     "grid.fault.diamter: not a config key"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\ngrid: {{fault.type: [crack]}}\n",
     "fault.type = 'crack': one of none, inner, outer, ball"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\n"
     "random: {{sensor.noise_stddev: {{normal: [0, 1]}}}}\n",
     "random.sensor.noise_stddev: expected exactly one of"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\n"
     "random: {{fault.diameter: {{loguniform: [0, 1.0e-3]}}}}\n", "needs 0 < lo"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\nformat: csv\n",
     "format: 'csv': one of npz, mat"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\nchannels: [right/acc]\n",
     "channels: 'right/acc': one of"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\ngrid: {{speed.initial: [1, 2]}}\n"
     "split: {{by: sensor.noise_stddev, test: [0.1]}}\n", "split.by: 'sensor.noise_stddev' must "
     "be one of the grid keys"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\n"
     "split: {{fractions: {{train: 0.5, test: 0.4}}}}\n", "the shares must add up to 1"),
    ("base: {root}/config/paper_jis6306.yaml\nduration: 1\ncolour: red\n",
     "colour: unknown key"),
    ("base: {root}/config/paper_jis6306.yaml\nscenario: nope.yaml\n", "cannot read"),
])
def test_a_bad_design_is_refused_before_anything_runs(tmp_path, text, message):
    with pytest.raises(DesignError, match=".*" + message.replace("(", r"\(").replace(
            "[", r"\[")):
        loads_design(text.format(root=ROOT), tmp_path / "d.yaml")


def test_the_cli_refuses_a_bad_design_with_one_line(tmp_path):
    path = write_design(tmp_path, "base: {root}/config/paper_jis6306.yaml\nduration: 1\n"
                        "grid: {{fault.diameter: [0.5]}}\n")
    res = subprocess.run([str(BIN / "bearing-sim"), "dataset", str(path), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=bound(120))
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "fault.diameter = 0.5: must be < bearing.ball_diameter" in res.stderr
    assert not (tmp_path / "out").exists()


def test_scenarios_set_the_length_and_the_label(tmp_path):
    (tmp_path / "grow.yaml").write_text(
        "events:\n  - {at: 0.1, fault: {type: outer, bearing: right, diameter: 2.0e-4, "
        "name: spall}}\n  - {at: 0.15, grow: {fault: spall, to: 6.0e-4, over: 0.15}}\n")
    path = write_design(tmp_path, """
base: {root}/config/healthy_jis6306.yaml
scenario: grow.yaml
repeats: 2
""")
    design = load_design(path)
    assert [r.duration for r in design.runs] == [0.3, 0.3]
    out = tmp_path / "out"
    run_design(design, out, workers=1, progress=False)
    for row in manifest(out):
        assert row["label"] == "outer" and row["onset_s"] == pytest.approx(0.1, abs=0.02)
        assert 2e-4 < row["fault_diameter_m"] <= 6e-4        # grown, at the last block
        assert row["scenario"] == "grow.yaml"


def listening(pids):
    import psutil

    out = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        out += [c.laddr for c in conns if c.status == psutil.CONN_LISTEN]
    return out


def test_a_local_cluster_listens_on_loopback_only():
    import psutil

    with cluster(2) as (client, n):
        assert n == 2
        me = psutil.Process()
        pids = [me.pid] + [c.pid for c in me.children(recursive=True)]
        addrs = listening(pids)
        assert addrs, "the scheduler listens somewhere"
        assert {a.ip for a in addrs} == {"127.0.0.1"}, addrs
        assert client.dashboard_link.startswith("http://127.0.0.1:")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_runs_on_a_real_scheduler_and_worker_started_as_processes(reference, tmp_path):
    path, ref = reference
    port = free_port()
    env = dict(os.environ)
    sched = subprocess.Popen([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                              str(port), "--dashboard-address", "127.0.0.1:0"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([str(BIN / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--host",
                               "127.0.0.1", "--nthreads", "1", "--nworkers", "1",
                               "--dashboard-address", "127.0.0.1:0"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from distributed import Client

        with Client(f"tcp://127.0.0.1:{port}", timeout="30s") as c:
            c.wait_for_workers(1, timeout=bound(60))
        import psutil
        pids = [sched.pid, worker.pid] + [p.pid for p in psutil.Process(worker.pid).children(
            recursive=True)]
        assert {a.ip for a in listening(pids)} == {"127.0.0.1"}
        out = tmp_path / "remote"
        env2 = dict(env, DASK_SCHEDULER_ADDRESS=f"tcp://127.0.0.1:{port}")
        res = subprocess.run([str(BIN / "bearing-sim"), "dataset", str(path), "--out", str(out),
                              "-q"], env=env2, capture_output=True, text=True, timeout=bound(300))
        assert res.returncode == 0, res.stderr
        assert "8 ok" in res.stderr and "1 workers" in res.stderr
        assert run_files(out) == run_files(ref)
    finally:
        for p in (worker, sched):
            p.send_signal(signal.SIGINT)
        for p in (worker, sched):
            try:
                p.wait(timeout=bound(20))
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.parametrize("name,runs,seconds", [("cwru_grid", 48, 96.0),
                                               ("variable_speed", 24, 180.0),
                                               ("run_to_failure", 10, 165.0)])
def test_ready_made_designs_are_valid(name, runs, seconds):
    design = load_design(ROOT / "designs" / f"{name}.yaml")
    assert len(design.runs) == runs
    assert design.simulated_seconds == pytest.approx(seconds)


def test_the_node_and_simulate_paths_never_import_dask():
    code = ("import sys, bearing_sim_ros.cli, bearing_sim_ros.rig.frontend, "
            "bearing_sim_ros.datasets.design, bearing_sim_ros.datasets.runner, "
            "bearing_sim_ros.datasets.writers; "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'dask', 'distributed', "
            "'pyarrow'}))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=bound(120))
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_ctrl_c_keeps_the_finished_runs_and_leaves_nothing_partial(reference, tmp_path):
    path, ref = reference
    out = tmp_path / "interrupted"
    proc = subprocess.Popen([str(BIN / "bearing-sim"), "dataset", str(path), "--out", str(out),
                             "-j", "1", "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=default_sigint)
    end = time.monotonic() + bound(120)
    while len(list((out / "runs").glob("*.json"))) < 2:
        assert proc.poll() is None and time.monotonic() < end, "no progress before Ctrl-C"
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=bound(60))
    assert proc.returncode == 130, err
    assert "run the same command to resume" in err and "Traceback" not in err
    rows = manifest(out)
    done = [r for r in rows if r["status"] == "ok"]
    assert len(rows) == 8 and 2 <= len(done) < 8
    assert {r["status"] for r in rows} == {"ok", "pending"}
    for r in done:                                   # what is kept is whole and right
        assert (out / r["file"]).read_bytes() == run_files(ref)[Path(r["file"]).name]
    assert leftovers(out) == []
