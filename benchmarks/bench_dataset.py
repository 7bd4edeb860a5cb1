"""Dataset engine throughput with 1 and 2 workers, and the memory of a chunked long run.

    .venv/bin/python benchmarks/bench_dataset.py [--runs 8] [--seconds 5] [--rounds 4]

Prints, measured in one run:
  * simulated seconds per wall second of the paper case design (``--runs`` runs of
    ``--seconds`` s at 48 kHz, both accelerometers and the speed, NPZ) with 1 and 2 Dask workers,
    alternating 1, 2, 1, 2 ... for ``--rounds`` rounds; each cluster is started and
    warmed first, so the figures are the engine's, not the start-up's;
  * the speed-up of 2 workers over 1 and the scaling efficiency (speed-up / 2);
  * the peak RSS of ``bearing-sim simulate -d 60 --out`` (written in chunks)
    against the size of the run's arrays, which is what holding it in RAM costs.
Figures on a shared machine vary from run to run; compare the ratios.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.datasets.design import loads_design  # noqa: E402
from bearing_sim_ros.datasets.engine import cluster  # noqa: E402
from bearing_sim_ros.datasets.runner import execute  # noqa: E402

DESIGN = """
base: {root}/config/paper_jis6306.yaml
duration: {seconds}
seed: {seed}
repeats: {repeats}
channels: [right/accel, left/accel, shaft/speed]
grid:
  fault.type: [none, inner, outer, ball]
random:
  sensor.noise_stddev: {{uniform: [0.01, 0.1]}}
"""


def design(runs: int, seconds: float, seed: int, tmp: Path):
    text = DESIGN.format(root=ROOT, seconds=seconds, seed=seed, repeats=max(1, runs // 4))
    return loads_design(text, tmp / "bench.yaml")


def timed_batch(client, specs, out: Path) -> float:
    """Simulated seconds per wall second for one batch of runs on ``client``."""
    start = time.perf_counter()
    rows = client.gather(client.map(execute, specs, out_dir=str(out), pure=False))
    wall = time.perf_counter() - start
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    return sum(s.duration for s in specs) / wall


def throughput(runs: int, seconds: float, rounds: int) -> dict[int, list[float]]:
    rates = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        clusters = {n: cluster(n) for n in (1, 2)}
        clients = {n: ctx.__enter__()[0] for n, ctx in clusters.items()}
        try:
            for n, client in clients.items():        # warm every worker: imports, numba cache
                (tmp / f"warm{n}" / "runs").mkdir(parents=True)
                timed_batch(client, design(4 * n, 0.1, 99, tmp).runs[:2 * n], tmp / f"warm{n}")
            for r in range(rounds):
                for n in (1, 2):
                    out = tmp / f"r{r}n{n}"
                    out.mkdir()
                    (out / "runs").mkdir()
                    rates[n].append(timed_batch(clients[n], design(runs, seconds, r, tmp).runs,
                                                out))
                    print(f"  round {r + 1}: {n} worker{'s' if n > 1 else ''}: "
                          f"{rates[n][-1]:.2f} simulated s per wall s", flush=True)
        finally:
            for ctx in clusters.values():
                ctx.__exit__(None, None, None)
    return rates


def long_run_memory(seconds: float) -> tuple[float, float]:
    """(peak RSS MB of a chunked simulate --out, MB of the run's arrays).

    The simulate process is the only child of a fresh Python, so the peak is its own
    (this process's Dask workers are children too, and would mask it).
    """
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "long.npz"
        cmd = [str(Path(sys.executable).parent / "bearing-sim"), "simulate", "--config",
               str(ROOT / "config" / "paper_jis6306.yaml"), "-d", str(seconds), "-q", "--out",
               str(out)]
        probe = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True, "
                 "stderr=subprocess.DEVNULL); "
                 "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
        res = subprocess.run([sys.executable, "-c", probe, *cmd], capture_output=True,
                             text=True, check=True)
        return int(res.stdout.strip()) / 1024, out.stat().st_size / 1e6


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--runs", type=int, default=8)
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--rounds", type=int, default=4)
    p.add_argument("--long", type=float, default=60.0, help="s of the chunked long run")
    a = p.parse_args()
    print(f"dataset engine: {a.runs} runs of {a.seconds:g} s (paper case, 48 kHz, accelerometers "
          "and speed, NPZ), "
          f"1 and 2 workers alternating, {a.rounds} rounds")
    rates = throughput(a.runs, a.seconds, a.rounds)
    one, two = statistics.median(rates[1]), statistics.median(rates[2])
    ratios = [b / a for a, b in zip(rates[1], rates[2])]
    print(f"  median: 1 worker {one:.2f}, 2 workers {two:.2f} simulated s per wall s")
    print(f"  speed-up 2 vs 1, per round: {', '.join(f'{r:.2f}' for r in ratios)}; median "
          f"{statistics.median(ratios):.2f}x (scaling efficiency "
          f"{statistics.median(ratios) / 2:.0%})")
    rss, size = long_run_memory(a.long)
    print(f"long run: simulate -d {a.long:g} --out: peak RSS {rss:.0f} MB; the run's arrays "
          f"are {size:.0f} MB (what holding it in RAM would add)")


if __name__ == "__main__":
    main()
