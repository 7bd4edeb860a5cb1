"""The dataset engine's own behaviour: the summary it returns, the manifest's column
types, its progress line, its cluster (loopback, one thread per worker), and the clean-up
before and after a run. One small design runs on a real LocalCluster once for the module.
"""

import contextlib
import io
import logging
import os
import re
import time

import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from bearing_sim_ros.datasets import engine as engine_module
from bearing_sim_ros.datasets.design import loads_design
from bearing_sim_ros.datasets.engine import (EngineError, Summary, cluster, run_design,
                                             write_manifest)

from conftest import ROOT

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

# Three runs of 1 s: two fine, one that diverges (a 1 mm eccentricity at 1000 rad/s).
DESIGN = (f"base: {ROOT}/config/paper_jis6306.yaml\nduration: 1.0\n"
          "grid:\n  speed.initial: [1000.0]\n  rotor.eccentricity: [1.0e-5, 2.0e-5, 1.0e-3]\n")


class SteppedClock:
    """The engine's ``time`` module, but perf_counter advances STEP s at every call, so
    the wall time and the rate it reports are known exactly whatever the machine."""

    STEP = 1.0

    def __init__(self):
        self.now = 0.0

    def perf_counter(self):
        self.now += self.STEP
        return self.now

    def __getattr__(self, name):
        return getattr(time, name)


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    out = tmp_path_factory.mktemp("engine") / "out"
    design = loads_design(DESIGN, out.parent / "design.yaml")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.MonkeyPatch.context() as mp:
        mp.setattr(engine_module, "time", SteppedClock())
        summary = run_design(design, out, workers=1, progress=True)
    return design, out, summary, err.getvalue()


def test_the_summary_counts_the_runs_and_only_the_simulated_seconds_of_good_ones(ran):
    _, _, s, _ = ran
    assert (s.runs, s.ok, s.failed, s.skipped, s.workers) == (3, 2, 1, 0, 1)
    assert s.simulated == pytest.approx(2.0, abs=1e-12)      # the failed run's 1 s: not
    # The clock is read at the start, once per finished run and at the end.
    assert s.wall == 4 * SteppedClock.STEP and s.rate == pytest.approx(s.simulated / s.wall)


def test_the_progress_line_counts_the_runs_and_shows_the_rate(ran):
    _, _, s, err = ran
    # Written to a log (stderr is not a terminal here): plain lines, no carriage returns.
    assert "\r" not in err
    last = err.strip().splitlines()[-1]
    assert "out: 3 of 3 runs" in last, last
    rate = float(re.search(r"([0-9.]+) simulated s per wall s", last).group(1))
    # Simulated seconds over the time since the start, at the last of the three runs:
    # 2 s (the failed run's second does not count) over three clock steps.
    assert rate == pytest.approx(2.0 / (3 * SteppedClock.STEP), abs=0.05)


def test_a_design_whose_runs_are_all_done_starts_no_cluster(ran):
    design, out, _, _ = ran
    # The good run alone: the same spec (index, condition, seed), so its file is reused.
    good = loads_design(DESIGN.replace(", 1.0e-3]", "]"), design.path)
    assert [r.digest() for r in good.runs] == [r.digest() for r in design.runs[:2]]
    again = run_design(good, out, progress=False)
    assert (again.runs, again.skipped, again.ok, again.failed) == (2, 2, 2, 0)
    assert again.workers == 0 and again.simulated == 0.0 and again.rate == 0.0


def test_leftovers_of_an_interrupted_run_are_cleaned_before_and_after(ran):
    design, out, _, _ = ran
    (out / "runs" / ".00000.npz.partial").write_bytes(b"half a run")
    (out / ".tmp").mkdir(exist_ok=True)
    (out / ".tmp" / ".spool-x").mkdir()
    # The failed run is retried (and fails again); the good ones are reused. The progress
    # is on by default, and starts at the runs already done.
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        s = run_design(design, out, workers=1)
    assert (s.skipped, s.ok, s.failed) == (2, 2, 1)
    assert "2 of 3 runs (2 already there)" in err.getvalue() and "3 of 3 runs" in err.getvalue()
    assert not (out / ".tmp").exists()
    assert [p.name for p in (out / "runs").iterdir() if p.name.startswith(".")] == []


def test_the_summary_rate_is_zero_for_no_time():
    assert Summary(1, 1, 0, 0, 0.0, 2.0, 1).rate == 0.0
    assert Summary(1, 1, 0, 0, 0.5, 2.0, 1).rate == 4.0
    assert Summary(1, 1, 0, 0, 4.0, 2.0, 1).rate == 0.5


def test_manifest_columns_have_one_type_each_and_keep_their_nulls(tmp_path):
    rows = [{"run_id": "00000", "n": 1, "x": 1, "mixed": 1, "s": "a", "gap": None,
             "flag": True},
            {"run_id": "00001", "n": 2, "x": 2.5, "mixed": "b", "s": "c", "gap": 3,
             "flag": False},
            {"run_id": "00002", "n": None, "x": None, "mixed": None, "s": None, "gap": None,
             "flag": None}]
    write_manifest(tmp_path, rows)
    table = pq.read_table(tmp_path / "manifest.parquet")
    col = {name: table.column(name).to_pylist() for name in table.column_names}
    assert col["n"] == [1, 2, None] and str(table.schema.field("n").type) == "int64"
    assert col["x"] == [1.0, 2.5, None] and str(table.schema.field("x").type) == "double"
    assert col["mixed"] == ["1", "b", None] and str(table.schema.field("mixed").type) == "string"
    assert col["s"] == ["a", "c", None] and col["gap"] == [None, 3, None]
    assert col["flag"] == [True, False, None] and str(table.schema.field("flag").type) == "bool"
    # The leading columns first, in their order, then the rest sorted.
    assert table.column_names[:8] == ["run_id", "file", "status", "error", "split", "seed",
                                      "sha256", "label"]
    assert table.column_names[8:] == sorted(table.column_names[8:])
    csv = pacsv.read_csv(tmp_path / "manifest.csv")
    assert csv.column("x").to_pylist() == [1.0, 2.5, None]


def test_the_cluster_is_on_loopback_with_one_thread_per_worker(caplog):
    caplog.set_level(logging.INFO)
    with cluster(workers=1) as (client, n):
        info = client.scheduler_info()
        workers = info["workers"]
        assert n == 1 and len(workers) == 1
        assert info["address"].startswith("tcp://127.0.0.1:")
        assert all(w["nthreads"] == 1 and a.startswith("tcp://127.0.0.1:")
                   for a, w in workers.items())
        dashboard = client.dashboard_link or ""
        assert dashboard == "" or "127.0.0.1" in dashboard
        # Dask's own pre-spawn settings, less the malloc trim threshold (a run took 1.3x
        # its time under it), unless this process's environment sets one.
        env = client.run(lambda: {k: os.environ.get(k) for k in
                                  ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")})
        assert list(env.values()) == [{"MALLOC_TRIM_THRESHOLD_":
                                       os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                       "OMP_NUM_THREADS": "1"}]
    chatter = [r for r in caplog.records if r.name.split(".")[0] in ("distributed", "bokeh",
                                                                      "tornado")
               and r.levelno < logging.WARNING]
    assert chatter == []


def test_without_a_worker_count_the_cluster_has_one_worker_per_core():
    with cluster() as (client, n):
        assert n == (os.cpu_count() or 1) == len(client.scheduler_info()["workers"])


def test_an_unreachable_scheduler_is_an_engine_error_naming_it():
    import dask
    # distributed's defaults first: a set() that makes the "distributed" section itself
    # removes it on leaving, defaults and all, and every later cluster fails (KeyError).
    import distributed  # noqa: F401
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(EngineError, match=r"cannot reach the Dask scheduler at "
                                               r"'tcp://127.0.0.1:9'"):
            with cluster(scheduler="tcp://127.0.0.1:9"):
                pass


def test_a_scheduler_without_workers_is_an_engine_error_after_the_wait(monkeypatch):
    assert engine_module.WORKER_WAIT == 60.0            # the docs' wait (datasets.md)
    from distributed import LocalCluster

    from bearing_sim_ros.datasets import engine
    monkeypatch.setattr(engine, "WORKER_WAIT", 1.0)
    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None,
                      processes=True) as bare:
        with pytest.raises(EngineError, match=r"has no workers \(waited 1 s\)"):
            with cluster(scheduler=bare.scheduler_address):
                pass


def test_only_the_interrupted_waits_cancellation_is_kept_out_of_the_log():
    """Ctrl-C during a client wait can make distributed's cancel callback fail on its event
    loop, and tornado logs that with a traceback (seen under make test-stress): that one
    message is dropped; any other error, from tornado or not, still shows."""
    import logging

    from bearing_sim_ros.datasets.engine import _quiet_interrupted_wait

    def record(text, *args):
        return logging.LogRecord("tornado.application", logging.ERROR, __file__, 1, text, args,
                                 None)

    cancel = "functools.partial(<function sync.<locals>.cancel at 0x7fe6750dbba0>)"
    assert not _quiet_interrupted_wait(record("Exception in callback %r", cancel))
    assert _quiet_interrupted_wait(record("Exception in callback %r", "functools.partial("
                                          "<function Worker.heartbeat at 0x1>)"))
    assert _quiet_interrupted_wait(record("Uncaught exception GET /status"))


def test_batches_keep_every_run_once_in_order_within_their_bounds():
    """Over random designs: the batches, joined, are the runs in order; none exceeds the
    run count that leaves BATCHES_PER_WORKER for each worker; and a batch of two or more
    stays within TASK_SAMPLES, while the run that would have taken it over starts the
    next one."""
    import numpy as np
    from types import SimpleNamespace

    rng = np.random.default_rng(7)
    for _ in range(200):
        runs = [SimpleNamespace(duration=float(d))
                for d in rng.choice([0.01, 0.2, 1.0, 5.0], size=rng.integers(1, 300))]
        workers = int(rng.integers(1, 5))
        rate = float(rng.choice([12000.0, 48000.0, 192000.0]))
        cut = engine_module.batches(runs, workers, lambda spec: rate)
        assert [r for b in cut for r in b] == runs
        most = -(-len(runs) // (engine_module.BATCHES_PER_WORKER * workers))
        cost = [[engine_module.FIXED_SAMPLES + r.duration * rate for r in b] for b in cut]
        for k, (b, c) in enumerate(zip(cut, cost)):
            assert 1 <= len(b) <= most
            assert len(b) == 1 or sum(c) <= engine_module.TASK_SAMPLES
            if k + 1 < len(cut) and len(b) < most:      # ended by the next run's cost
                assert sum(c) + cost[k + 1][0] > engine_module.TASK_SAMPLES


def test_batched_and_one_run_a_task_designs_write_the_same_files(tmp_path, monkeypatch):
    """Batching is only how runs travel to the workers: every file and row is the same as
    with one run a task (TASK_SAMPLES = 0)."""
    text = (f"base: {ROOT}/config/cwru_6205_de_12k.yaml\nduration: 0.05\nformat: npz\n"
            "channels: [right/accel]\nrepeats: 3\n"
            "grid:\n  fault.type: [none, inner, outer, ball]\n")
    design = loads_design(text, tmp_path / "design.yaml")
    assert len(engine_module.batches(list(design.runs), 1)) < len(design.runs) == 12
    run_design(design, tmp_path / "batched", workers=1, progress=False)
    monkeypatch.setattr(engine_module, "TASK_SAMPLES", 0)
    assert len(engine_module.batches(list(design.runs), 1)) == 12
    run_design(design, tmp_path / "single", workers=1, progress=False)
    rows = [pq.read_table(tmp_path / d / "manifest.parquet").to_pylist()
            for d in ("batched", "single")]
    assert rows[0] == rows[1] and {r["status"] for r in rows[0]} == {"ok"}
