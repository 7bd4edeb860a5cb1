"""Run a design on Dask distributed, resume it, and write its manifest.

The client plans, the workers simulate. By default :func:`cluster` starts a
``LocalCluster`` of processes with one thread each, one per core, with the
scheduler, the workers and the dashboard (if bokeh is installed) on
127.0.0.1. Given an address (``--scheduler`` or ``DASK_SCHEDULER_ADDRESS``) it
joins an existing cluster instead; its workers must see the dataset directory
at the same path.

Resume protocol. A worker writes a run's file under a temporary name and
renames it into place, then writes a sidecar ``runs/<id>.json`` (also
atomically) with the run's manifest row, the file's sha256 and the digest of
the spec that made it. A later run of the same design skips every run whose
file, sidecar, digest and checksum agree, and reruns the rest (failed runs
included). So a Ctrl-C or a SIGKILL of the client loses at most the runs in
flight, and never leaves a partial file under a run's name.

The manifest (``manifest.csv`` and ``manifest.parquet``, one row per run, in
run order) is written by the client at the end, and on an interrupt with the
runs not done marked ``pending``.

Batching. Dask spends some milliseconds of the same cores on every task, which
is more than a short run costs, so runs go out in batches (:func:`batches`):
consecutive runs until about a tenth of a second of work, and never so few
batches that a worker would wait for the others. Each run of a batch writes its
own file and sidecar as it ends, so resuming works run by run, as before.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .design import Design, RunSpec
from .runner import base_row, execute_batch, resumable, simulated_rate
from .writers import write_atomically

__all__ = ["cluster", "run_design", "write_manifest", "Summary", "EngineError"]

log = logging.getLogger("bearing_sim_ros.datasets")

#: Seconds between the plain progress lines written to a log (stderr not a terminal).
LOG_EVERY = 5.0
#: How long a client waits for an existing scheduler to have a worker (s).
WORKER_WAIT = 60.0

#: A batch's work, in simulated samples: runs join a batch until their samples, plus
#: FIXED_SAMPLES for each run's own costs, reach it. About 0.1 s on one core of the
#: development VM; a run longer than that is a batch of its own.
TASK_SAMPLES = 200_000

#: A run's costs besides its samples (config, rest state, Rig, files), in samples: the
#: intercept of a run's time against its length (bench_run_cost.py), about 1.5 ms.
FIXED_SAMPLES = 3_000

#: At least this many batches per worker, so that none waits idle while another works.
BATCHES_PER_WORKER = 4

#: Columns that lead the manifest, in this order; the rest follow sorted.
LEADING = ("run_id", "file", "status", "error", "split", "seed", "sha256", "label")


class EngineError(RuntimeError):
    """The cluster cannot be used (unreachable scheduler, no workers)."""


@dataclass
class Summary:
    runs: int
    ok: int
    failed: int
    skipped: int
    wall: float              # s
    simulated: float         # s simulated in this invocation
    workers: int

    @property
    def rate(self) -> float:
        """Simulated seconds per wall second."""
        return self.simulated / self.wall if self.wall > 0 else 0.0


def _quiet_interrupted_wait(record: logging.LogRecord) -> bool:
    """Drop one known message: when Ctrl-C interrupts a client call that waits on the
    cluster, distributed cancels that wait on its event loop, and the cancellation can
    fail there once the wait is already gone; tornado then logs the failure with a
    traceback. The interrupt itself is handled (the CLI says what was kept), so that
    traceback is only noise. Every other message passes."""
    return not (record.getMessage().startswith("Exception in callback")
                and "sync.<locals>.cancel" in record.getMessage())


@contextlib.contextmanager
def cluster(workers: int | None = None, scheduler: str | None = None):
    """A connected ``distributed.Client``: to ``scheduler``, or to a new loopback LocalCluster.

    Yields (client, number of workers).
    """
    import dask
    from distributed import Client, LocalCluster

    # The CLI logs at INFO; the cluster's own chatter (start, stop, every worker) is noise.
    for name in ("distributed", "bokeh", "tornado"):
        logging.getLogger(name).setLevel(logging.WARNING)
    logging.getLogger("tornado.application").addFilter(_quiet_interrupted_wait)
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") or None
    if address:
        try:
            # The connect timeout is Dask's own (distributed.comm.timeouts.connect, 30 s).
            client = Client(address)
        except (OSError, TimeoutError) as exc:
            raise EngineError(f"cannot reach the Dask scheduler at {address!r}: {exc}") from None
        try:
            try:
                client.wait_for_workers(1, timeout=WORKER_WAIT)
            except TimeoutError:
                raise EngineError(f"the Dask scheduler at {address!r} has no workers "
                                  f"(waited {WORKER_WAIT:g} s)") from None
            yield client, len(client.scheduler_info().get("workers", {}))
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.nanny.pre-spawn-environ": _worker_environ()}), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR,
                         worker_dashboard_address=None) as lc, Client(lc) as client:
        yield client, n


def _worker_environ() -> dict:
    """What the nanny sets in a local worker's environment before it starts it.

    Dask's default, for workers whose memory grows, has ``MALLOC_TRIM_THRESHOLD_=65536``.
    Setting it also fixes glibc's mmap threshold, which otherwise adapts, so every block's
    arrays are mapped and unmapped afresh: a run took 1.3x its time in such a worker
    (against the client, in alternation; ``benchmarks/bench_design.py`` times a whole
    design). A run's memory does not grow (its blocks are written as they come), so the
    workers started here keep glibc's defaults; a value in this process's environment
    still goes through to them.
    """
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}))
    environ["MALLOC_TRIM_THRESHOLD_"] = None           # None: not set (Dask's convention)
    return environ


def write_manifest(out: Path, rows: list[dict]) -> None:
    """``manifest.csv`` and ``manifest.parquet`` from the rows, each written atomically."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    names = list(LEADING)
    for row in rows:
        names += [k for k in row if k not in names]
    names = names[:len(LEADING)] + sorted(names[len(LEADING):])
    columns = {}
    for name in names:
        values = [row.get(name) for row in rows]
        kinds = {type(v) for v in values if v is not None}
        if len(kinds) > 1 and not kinds <= {int, float}:
            values = [None if v is None else str(v) for v in values]   # one type per column
        elif kinds == {int, float}:
            values = [None if v is None else float(v) for v in values]
        columns[name] = values
    table = pa.table(columns)
    write_atomically(out / "manifest.parquet", lambda p: pq.write_table(table, p))
    write_atomically(out / "manifest.csv", lambda p: pacsv.write_csv(table, p))


def _clean(out: Path) -> None:
    """Remove spools and temporary names (a worker killed mid-write leaves them)."""
    shutil.rmtree(out / ".tmp", ignore_errors=True)
    for p in (out / "runs").glob(".*.partial"):
        p.unlink(missing_ok=True)


def batches(todo: list[RunSpec], workers: int, rate=simulated_rate) -> list[list[RunSpec]]:
    """``todo`` cut into consecutive batches, one Dask task each.

    A batch ends when one more run would take its samples (``duration × rate(spec)``,
    plus :data:`FIXED_SAMPLES`) past :data:`TASK_SAMPLES`, or its runs past the count
    that leaves :data:`BATCHES_PER_WORKER` batches for each of ``workers``.

    >>> from types import SimpleNamespace as Spec
    >>> at_12k = lambda spec: 12000.0
    >>> [len(b) for b in batches([Spec(duration=0.2)] * 1000, 2, at_12k)]
    ... # 2400 + 3000 samples a run: 37 runs make 199,800
    [37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 37, 1]
    >>> [len(b) for b in batches([Spec(duration=0.2)] * 20, 2, at_12k)]
    [3, 3, 3, 3, 3, 3, 2]
    >>> [len(b) for b in batches([Spec(duration=d) for d in (0.2, 30.0, 0.2, 0.2)], 1, at_12k)]
    [1, 1, 1, 1]
    """
    most = max(1, -(-len(todo) // (BATCHES_PER_WORKER * max(1, workers))))
    out, current, load = [], [], 0.0
    for spec in todo:
        cost = FIXED_SAMPLES + spec.duration * rate(spec)
        if current and (len(current) >= most or load + cost > TASK_SAMPLES):
            out.append(current)
            current, load = [], 0.0
        current.append(spec)
        load += cost
    if current:
        out.append(current)
    return out


def run_design(design: Design, out_dir, *, workers: int | None = None,
               scheduler: str | None = None, progress: bool = True) -> Summary:
    """Make every run of ``design`` in ``out_dir`` that is not already there; write the manifest."""
    from tqdm import tqdm

    out = Path(out_dir).resolve()
    (out / "runs").mkdir(parents=True, exist_ok=True)
    _clean(out)                                         # what an interrupted invocation left
    write_atomically(out / "design.yaml", lambda p: Path(p).write_text(design.text))

    rows: dict[str, dict] = {}
    todo = []
    for spec in design.runs:
        done = resumable(spec, out)
        if done is not None:
            rows[spec.run_id] = done
        else:
            todo.append(spec)
    skipped = len(rows)
    started = time.perf_counter()
    simulated = 0.0
    n_workers = 0
    try:
        if todo:
            with cluster(workers, scheduler) as (client, n_workers):
                from distributed import as_completed

                tasks = batches(todo, n_workers)
                futures = client.map(execute_batch, tasks, out_dir=str(out), pure=False,
                                     key=[f"bearing-sim-runs-{b[0].run_id}-{len(b)}-"
                                          f"{b[0].digest()[:12]}" for b in tasks])
                # A bar on a terminal; on a file or pipe (a log), a plain line at the
                # start, every LOG_EVERY seconds and at the end, not a carriage return
                # per run. The clock is the one read for the rate (no extra reads).
                terminal = progress and sys.stderr.isatty()
                count, last_line = skipped, 0.0

                def line(rate):
                    print(f"dataset {out.name}: {count} of {len(design.runs)} runs"
                          + (f", {rate:.1f} simulated s per wall s" if rate is not None
                             else f" ({skipped} already there)"), file=sys.stderr, flush=True)
                if progress and not terminal and skipped:
                    line(None)
                with tqdm(total=len(design.runs), initial=skipped, unit="run",
                          disable=not terminal, dynamic_ncols=True) as bar:
                    for future in as_completed(futures):
                        done = future.result()
                        for row in done:
                            rows[row["run_id"]] = row
                            if row["status"] == "ok":
                                simulated += row["duration_s"]
                        elapsed = time.perf_counter() - started
                        rate = simulated / max(elapsed, 1e-9)
                        bar.set_postfix_str(f"{rate:.1f} sim s/s")
                        bar.update(len(done))
                        count += len(done)
                        if progress and not terminal and (elapsed - last_line >= LOG_EVERY
                                                          or count == len(design.runs)):
                            last_line = elapsed
                            line(rate)
    finally:
        # A run a worker finished after the client stopped listening is on disk all the
        # same: its verified sidecar row stands; the rest are pending.
        ordered = [rows.get(s.run_id) or resumable(s, out) or base_row(s) for s in design.runs]
        write_manifest(out, ordered)
        _clean(out)
    statuses = [r["status"] for r in ordered]
    return Summary(runs=len(ordered), ok=statuses.count("ok"), failed=statuses.count("failed"),
                   skipped=skipped, wall=time.perf_counter() - started, simulated=simulated,
                   workers=n_workers)
