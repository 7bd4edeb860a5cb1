"""Mutation testing of the core with cosmic-ray; writes mutation/RESULTS.md.

    .venv/bin/python mutation/run.py [MODULE ...] [--lanes 2] [--report-only] [--retest]
    .venv/bin/python mutation/run.py --collect /tmp/mutation-XXXX   # after a stopped run
    .venv/bin/python mutation/run.py --resume MODULE                 # then its remainder

For each module of ``mutation/plan.toml`` (or those named), in a copy of the
working tree (never the checkout itself: a run that is killed leaves a mutant
only in the copy), cosmic-ray writes each mutant into the source file on disk,
runs the module's test subset, and restores it. Modules run ``--lanes`` at a
time, each lane in its own copy with its own numba cache; a module with
``shards = n`` in the plan has its mutants dealt out over n lanes. Each module's
outcome goes to ``mutation/results/<module>.json``; ``RESULTS.md`` is rebuilt
from every stored result, so modules can be run one at a time. A run that is
stopped leaves its lanes in ``/tmp/mutation-*``; ``--collect`` stores what they
had finished, marked partial with the number of mutants not run; ``--resume``
later runs only those and stores the module whole.

A surviving mutant is either killed by a new test or listed in
``mutation/equivalent.toml`` with a one-line reason; an entry matches by module,
operator, the text of the mutated line and, if given, the enclosing function
and the mutated text, so it outlives edits elsewhere. A listed mutant that
survived the module's stored run would cost a whole test subset and cannot
change the kill rate, so it is recorded without being run; ``--all`` runs them
too (to see whether new tests now kill one), with ``--retest`` as well.

Each lane's tests go through a fork server (``mutation/forkserver.py``), which
imports pytest, numpy, scipy and numba once, so a mutant's run starts at its
first test instead of a second later.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import json
import math
import os

import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = ROOT / "mutation"
RESULTS = HERE / "results"
BIN = Path(sys.executable).parent
#: The output cosmic-ray stores for a mutant equivalent.toml lists, not run (see --all).
LISTED = "listed in mutation/equivalent.toml; not run"


def load_plan() -> dict:
    with open(HERE / "plan.toml", "rb") as f:
        return tomllib.load(f)


def load_equivalents() -> list[dict]:
    path = HERE / "equivalent.toml"
    if not path.exists():
        return []
    with open(path, "rb") as f:
        entries = tomllib.load(f).get("equivalent", [])
    for e in entries:
        for key in ("module", "operator", "line", "reason"):
            if not e.get(key):
                sys.exit(f"mutation/equivalent.toml: an entry lacks {key!r}: {e}")
    return entries


def copy_tree(dest: Path) -> None:
    """The working tree as git sees it (tracked and untracked-not-ignored files)."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT,
                           check=True, capture_output=True).stdout.split(b"\0")
    for name in filter(None, files):
        src = ROOT / name.decode()
        if src.is_file():
            target = dest / name.decode()
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


def slug(module: str) -> str:
    return module.replace("/", ".").removesuffix(".py")


def expected_cost(module: str) -> float:
    """A rough cost of mutating ``module``: its stored record's mutants times its tests'
    time (s); infinite without a record, so an unknown module starts first."""
    path = RESULTS / f"{slug(module)}.json"
    if not path.exists():
        return math.inf
    record = json.loads(path.read_text())
    return len(record["mutants"]) * max(record["baseline_s"], 1.0)


def lane_env(lane: Path) -> dict:
    # Bounds checks on in compiled code: an index off by one in the kernel then fails
    # as it would in Python, instead of reading or writing past an array unseen.
    # The ahead-of-time twins (build_twins) serve only unmutated source: a mutated
    # module's hash matches no build, so its mutants always run on the JIT, checked.
    return dict(os.environ, PYTHONPATH=str(lane), NUMBA_CACHE_DIR=str(lane / ".numba"),
                NUMBA_BOUNDSCHECK="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONDONTWRITEBYTECODE="1", BEARING_SIM_REQUIRE_AOT="1")


def build_twins(lane: Path) -> None:
    """``make aot`` in the lane, as ``make test`` does (a check once they are built)."""
    subprocess.run([str(BIN / "python"), "-m", "bearing_sim_ros.physics.aot"], cwd=lane,
                   env=lane_env(lane), check=True, stdout=subprocess.DEVNULL)


def test_command(spec: dict, lane: Path) -> str:
    """The module's test subset, run by the lane's fork server (mutation/forkserver.py)."""
    return (f"{BIN / 'python'} {lane / 'mutation' / 'forkserver.py'} run {lane / 'tests.sock'} "
            f"-x -q -p no:cacheprovider -o addopts=--doctest-modules {' '.join(spec['tests'])}")


@contextlib.contextmanager
def fork_server(lane: Path):
    """The lane's fork server, for as long as the block runs."""
    sock = lane / "tests.sock"
    proc = subprocess.Popen([str(BIN / "python"), str(lane / "mutation" / "forkserver.py"),
                             "serve", str(sock)], cwd=lane, env=lane_env(lane),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not sock.exists():
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the fork server of {lane} did not start")
            time.sleep(0.05)
        yield
        if proc.poll() is not None:     # the tests ran without it (slower, still right)
            print(f"warning: the fork server of {lane} stopped during the run", flush=True)
    finally:
        proc.terminate()
        proc.wait()


def retest(module: str, spec: dict, lane: Path, run_listed: bool = False) -> dict:
    """Run a stored result's survivors again against today's tests (after new ones); with
    ``run_listed``, the listed equivalents that were recorded without a run too."""
    record = json.loads((RESULTS / f"{slug(module)}.json").read_text())
    env, command = lane_env(lane), test_command(spec, lane)
    original = (lane / module).read_bytes()
    source_moved(module, record, lane)
    changed = 0
    # As in a full run: a mutant whose tests run far too long (an endless loop) is
    # killed by its timeout.
    timeout = record.get("timeout_s") or max(30.0, 4.0 * record.get("baseline_s", 0.0) + 20.0)
    for m in record["mutants"]:
        if m["outcome"] != "survived" or (m.get("listed") and not run_listed):
            continue
        m.pop("listed", None)               # run now: its outcome is what the tests say
        try:
            subprocess.run([str(BIN / "cosmic-ray"), "apply", module, m["operator"],
                            str(m["occurrence"])], cwd=lane, env=env, check=True,
                           capture_output=True)
            proc = subprocess.Popen(command, shell=True, cwd=lane, env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                    start_new_session=True)
            try:
                killed = proc.wait(timeout=timeout) != 0
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)     # the client too: the server then
                proc.wait()                             # stops its run
                killed = True
        finally:
            (lane / module).write_bytes(original)
        if killed:
            m["outcome"] = "killed"
            changed += 1
    record["tests"] = spec["tests"]
    record["retested"] = time.strftime("%Y-%m-%d")
    print(f"{module}: {changed} survivors now killed", flush=True)
    return record


def skip_other_shards(db: Path, shard: int, shards: int, done: frozenset = frozenset()) -> None:
    """Mark every mutant but shard ``shard`` of ``shards`` as skipped in the session ``db``,
    and every mutant in ``done`` (its (operator, occurrence): run before).

    The mutants are ordered by (operator, occurrence), which is the same in every
    lane, and dealt out in turn, so the shards of a module share its mutants out
    evenly and together cover each exactly once.
    """
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult
    with use_db(str(db), WorkDB.Mode.open) as work_db:
        items = sorted(work_db.pending_work_items,
                       key=lambda i: (i.mutations[0].operator_name, i.mutations[0].occurrence))
        for item in items:
            if (item.mutations[0].operator_name, item.mutations[0].occurrence) in done:
                work_db.set_result(item.job_id, WorkResult(
                    output="run before", worker_outcome=WorkerOutcome.SKIPPED))
        items = [i for i in items
                 if (i.mutations[0].operator_name, i.mutations[0].occurrence) not in done]
        for k, item in enumerate(items):
            if k % shards != shard:
                work_db.set_result(item.job_id, WorkResult(
                    output="another shard", worker_outcome=WorkerOutcome.SKIPPED))


def source_moved(module: str, record: dict, lane: Path) -> None:
    """Refuse a stored record whose mutants no longer match the module's source."""
    # A mutant is re-applied by its occurrence number, which only means the same
    # mutant while the source is the one the run saw.
    source = [s.strip() for s in (lane / module).read_text().splitlines()]
    # The recorded line comes from the mutant's diff: for a statement over several
    # lines it may be another line of that statement than the one the mutant is on.
    moved = [m for m in record["mutants"]
             if m["line"] not in source[max(0, m["line_no"] - 4):m["line_no"] + 3]]
    if moved:
        raise RuntimeError(f"{module} changed since its run (line {moved[0]['line_no']}); "
                           "run it again in full")


def mutant_timeout(cold: float) -> float:
    """The time (s) after which a mutant's tests count as hung, so killed.

    ``cold`` is the unmutated subset's first run, which compiles the kernel as a
    kernel mutant's run does: a surviving mutant runs the whole subset as that run
    did, and a killed one stops at its first failure (``-x``). A mutant that loops
    for ever (a step of
    1 * fs instead of 1 / fs: 13 of the kernel's 603) costs the whole
    timeout; half as long again and 5 s leaves a loaded lane room.
    """
    return max(15.0, 1.5 * cold + 5.0)


def run_module(module: str, spec: dict, exclude: list[str], lane: Path,
               shard: tuple[int, int] = (0, 1), resume: bool = False,
               run_listed: bool = False) -> dict:
    """Mutate ``module`` (its ``shard`` = (k, n): every n-th mutant from the k-th) in the
    copy at ``lane``; returns its result record. With ``resume``, only the mutants a
    stored partial record did not run are run, and the record returned holds both.
    The mutants equivalent.toml lists are recorded without being run, unless
    ``run_listed``."""
    before = None
    if resume:
        before = json.loads((RESULTS / f"{slug(module)}.json").read_text())
        source_moved(module, before, lane)
    env, command = lane_env(lane), test_command(spec, lane)
    # The unmutated subset, twice: the first run fills the numba cache.
    times = []
    for _ in range(2):
        t0 = time.monotonic()
        res = subprocess.run(command, shell=True, cwd=lane, env=env, capture_output=True,
                             text=True)
        times.append(time.monotonic() - t0)
    if res.returncode != 0:
        raise RuntimeError(f"{module}: its tests fail unmutated:\n{res.stdout[-3000:]}")
    cold, baseline = times
    timeout = mutant_timeout(cold)
    cfg = lane / "cosmic-ray.toml"
    exclude_toml = ", ".join(json.dumps(e) for e in exclude)
    cfg.write_text(f'''[cosmic-ray]
module-path = "{module}"
timeout = {timeout:.0f}
excluded-modules = []
test-command = {json.dumps(command)}

[cosmic-ray.distributor]
name = "local"

[cosmic-ray.filters.operators-filter]
exclude-operators = [{exclude_toml}]
''')
    db = lane / "session.sqlite"
    if db.exists():
        db.unlink()
    t0 = time.monotonic()
    for step in ([BIN / "cosmic-ray", "init", cfg, db],
                 [BIN / "cr-filter-operators", db, cfg],
                 [BIN / "cr-filter-pragma", db],
                 "listed",
                 "shard",
                 [BIN / "cosmic-ray", "exec", cfg, db]):
        if step == "listed":
            if not run_listed:
                skip_listed_equivalents(db, module, lane)
            continue
        if step == "shard":
            done = frozenset((m["operator"], m["occurrence"]) for m in before["mutants"]) \
                if before else frozenset()
            skip_other_shards(db, *shard, done)
            continue
        subprocess.run([str(s) for s in step], cwd=lane, env=env, check=True,
                       capture_output=True)
    mutants, pending = outcomes(module, lane, db)
    record = {"module": module, "target": spec.get("target", 80), "tests": spec["tests"],
              "baseline_s": round(baseline, 2), "timeout_s": round(timeout),
              "wall_s": round(time.monotonic() - t0, 1),
              "mutants": mutants}
    if before is not None:
        # Shards of a resumed run each carry the earlier mutants once between them.
        record["mutants"] += [m for m in before["mutants"] if shard[0] == 0]
        record["resumed"] = time.strftime("%Y-%m-%d")
        for key in ("retested",):
            if key in before:
                record[key] = before[key]
    return record


def outcomes(module: str, lane: Path, db: Path) -> tuple[list[dict], int]:
    """The mutants a cosmic-ray session has run, and how many it has not run yet."""
    dump = subprocess.run([str(BIN / "cosmic-ray"), "dump", str(db)], cwd=lane,
                          env=lane_env(lane), check=True, capture_output=True,
                          text=True).stdout
    source = (lane / module).read_text().splitlines()
    mutants, pending = [], 0
    for line in dump.splitlines():
        item, result = json.loads(line)
        if result is None:
            pending += 1
            continue
        if result["worker_outcome"] == "skipped" and result.get("output") != LISTED:
            continue
        m = item["mutations"][0]
        row = m["start_pos"][0]
        # The line as it was before the mutant, from cosmic-ray's diff: a lane whose run
        # was stopped may still hold the mutant it was testing.
        before = next((d[1:].strip() for d in (result.get("diff") or "").splitlines()
                       if d.startswith("-") and not d.startswith("---")), None)
        mutants.append({
            "operator": m["operator_name"], "occurrence": m["occurrence"], "line_no": row,
            "function": m.get("definition_name") or "",
            "line": before if before is not None else source[row - 1].strip(),
            "outcome": result["test_outcome"] or result["worker_outcome"],
            **({"listed": True} if result.get("output") == LISTED else {}),
            **({"timed_out": True} if result.get("output") == "timeout" else {}),
            "diff": "\n".join(d for d in (result.get("diff") or "").splitlines()
                              if d.startswith(("+", "-")) and not d.startswith(("+++", "---"))),
        })
    return mutants, pending


def collect(directory: Path) -> None:
    """Store what the lanes of a run that was stopped had finished, marked partial."""
    plan = load_plan()["modules"]
    found: dict[str, list] = {}
    for lane in sorted(Path(directory).glob("lane*")):
        cfg, db = lane / "cosmic-ray.toml", lane / "session.sqlite"
        if not (cfg.exists() and db.exists()):
            continue
        module = tomllib.loads(cfg.read_text())["cosmic-ray"]["module-path"]
        found.setdefault(module, []).append(outcomes(module, lane, db))
    for module, parts in found.items():
        spec = plan[module]
        record = {"module": module, "target": spec.get("target", 80), "tests": spec["tests"],
                  "baseline_s": 0.0, "wall_s": 0.0,
                  "mutants": sorted((m for ms, _ in parts for m in ms),
                                    key=lambda m: (m["line_no"], m["operator"], m["occurrence"])),
                  "not_run": sum(p for _, p in parts)}
        (RESULTS / f"{slug(module)}.json").write_text(json.dumps(record, indent=1))
        print(f"{module}: {len(record['mutants'])} mutants run, {record['not_run']} not run",
              flush=True)


def merge(records: list[dict]) -> dict:
    """One module's record from those of its shards (run side by side: the longest counts)."""
    out = dict(records[0])
    # Each shard records the listed equivalents it did not run; keep one of each.
    seen, out["mutants"] = set(), []
    for m in sorted((m for r in records for m in r["mutants"]), key=lambda m: bool(
            m.get("listed"))):
        if (m["operator"], m["occurrence"]) not in seen:
            seen.add((m["operator"], m["occurrence"]))
            out["mutants"].append(m)
    out["mutants"].sort(key=lambda m: (m["line_no"], m["operator"], m["occurrence"]))
    out["baseline_s"] = max(r["baseline_s"] for r in records)
    if all("timeout_s" in r for r in records):
        out["timeout_s"] = max(r["timeout_s"] for r in records)
    out["wall_s"] = max(r["wall_s"] for r in records)
    if len(records) > 1:
        out["shards"] = len(records)
    return out


def listed_reason(eq: list[dict], operator: str, line: str, function: str,
                  mutated: str) -> str | None:
    """The reason of the entry of ``eq`` (one module's equivalents) that lists this mutant."""
    return next((e["reason"] for e in eq if e["operator"] in ("*", operator)
                 and e["line"].strip() == line
                 and e.get("function", function) == function
                 and e.get("mutant", mutated).strip() == mutated), None)


def skip_listed_equivalents(db: Path, module: str, lane: Path) -> int:
    """Mark the pending mutants that ``equivalent.toml`` lists, and that survived the
    module's stored run, as skipped, each with its diff, so that the record shows them
    (as equivalent, not run); returns how many.

    An entry may name a line and any operator ("*"): on that line a mutant the tests
    kill is still run, since only one that survived before is skipped. A module
    without a stored run has every mutant run.
    """
    from cosmic_ray.mutating import MutationVisitor, _make_diff
    from cosmic_ray.plugins import get_operator
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome, WorkResult
    eq = [e for e in load_equivalents() if e["module"] == module]
    lines = {e["line"].strip() for e in eq}
    stored = RESULTS / f"{slug(module)}.json"
    survived = set()
    if stored.exists():
        for m in json.loads(stored.read_text())["mutants"]:
            if m["outcome"] == "survived":
                plus = next((d[1:].strip() for d in m["diff"].splitlines()
                             if d.startswith("+")), "")
                survived.add((m["operator"], m["line"], m.get("function", ""), plus))
    source = (lane / module).read_text()
    rows = source.splitlines()
    skipped = 0
    with use_db(str(db), WorkDB.Mode.open) as work_db:
        for item in list(work_db.pending_work_items):
            m = item.mutations[0]
            line = rows[m.start_pos[0] - 1].strip()
            if line not in lines:
                continue
            mutated_code = MutationVisitor.mutate_code(source, get_operator(m.operator_name)(),
                                                       m.occurrence)
            if mutated_code is None:
                continue
            diff = _make_diff(source, mutated_code, module)
            mutated = next((d[1:].strip() for d in diff
                            if d.startswith("+") and not d.startswith("+++")), "")
            if (m.operator_name, line, m.definition_name or "", mutated) not in survived:
                continue
            if listed_reason(eq, m.operator_name, line, m.definition_name or "",
                             mutated) is None:
                continue
            work_db.set_result(item.job_id, WorkResult(
                output=LISTED, diff="\n".join(diff), test_outcome=TestOutcome.SURVIVED,
                worker_outcome=WorkerOutcome.SKIPPED))
            skipped += 1
    return skipped


def summarize(record: dict, equivalents: list[dict]) -> dict:
    eq = [e for e in equivalents if e["module"] == record["module"]]
    counts = {"killed": 0, "survived": 0, "incompetent": 0, "equivalent": 0, "other": 0}
    survivors = []
    for m in record["mutants"]:
        outcome = m["outcome"]
        if outcome == "survived":
            where = m.get("function", "")
            mutated = next((d[1:].strip() for d in m["diff"].splitlines()
                            if d.startswith("+")), "")
            reason = listed_reason(eq, m["operator"], m["line"], where, mutated)
            if reason is not None:
                counts["equivalent"] += 1
                m["equivalent"] = reason
            else:
                counts["survived"] += 1
                survivors.append(m)
        elif outcome in counts:
            counts[outcome] += 1
        else:                       # a timeout or crash: the tests did not pass it
            counts["killed"] += 1
    live = counts["killed"] + counts["survived"]
    rate = 100.0 * counts["killed"] / live if live else 100.0
    return {"counts": counts, "rate": rate, "survivors": survivors}


def write_report() -> None:
    equivalents = load_equivalents()
    records = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))]
    lines = ["# Mutation testing results", "",
             "Made by `make mutation` (`mutation/run.py`, cosmic-ray); do not edit by hand.",
             "Kill rate = killed / (killed + survived); incompetent mutants (ones that do not",
             "even import) and equivalent ones (`mutation/equivalent.toml`) are left out.",
             "\"Survivors re-run\": the module's survivors were run again (`--retest`) against",
             "tests added after its full run. Equivalent mutants that the list names before",
             "the run are recorded without being run (\"not run\"; `--all` runs them).", "",
             "<!-- table: docs/testing.md includes what lies between these two lines -->",
             "| module | mutants | killed | survived | equivalent | incompetent | kill rate "
             "| target | tests' time | run time |", "|---|---|---|---|---|---|---|---|---|---|"]
    detail = ["<!-- end of table -->"]
    for r in records:
        s = summarize(r, equivalents)
        c = s["counts"]
        # A partial run has not shown the target met, whatever its rate so far.
        ok = ("**not shown**: partial" if r.get("not_run") else
              "met" if s["rate"] >= r["target"] else "**not met**")
        mark = " (survivors re-run)" if r.get("retested") else ""
        if r.get("not_run"):
            mark += f" (**partial**: {r['not_run']} mutants not run)"
        listed = sum(1 for m in r["mutants"] if m.get("listed"))
        eq_cell = f"{c['equivalent']} ({listed} not run)" if listed else f"{c['equivalent']}"
        lines.append(f"| `{r['module']}`{mark} | {len(r['mutants'])} | {c['killed']} | "
                     f"{c['survived']} | {eq_cell} | {c['incompetent']} | "
                     f"{s['rate']:.1f} % | {r['target']} % ({ok}) | {r['baseline_s']} s | "
                     f"{r['wall_s'] / 60:.1f} min |")
        if s["survivors"]:
            detail += ["", f"## Survivors in `{r['module']}`", ""]
            for m in s["survivors"]:
                mutated = next((d[1:].strip() for d in m["diff"].splitlines()
                                if d.startswith("+")), "?")
                detail.append(f"- line {m['line_no']} ({m.get('function') or 'module'}) "
                              f"`{m['operator']}`: `{m['line']}` -> `{mutated}`")
    eq_lines = []
    for r in records:
        for m in r["mutants"]:
            if m.get("equivalent"):
                eq_lines.append(f"- `{r['module']}` line {m['line_no']} `{m['operator']}`: "
                                f"{m['equivalent']}")
    if eq_lines:
        detail += ["", "## Equivalent mutants", "", *eq_lines]
    (HERE / "RESULTS.md").write_text("\n".join(lines + detail) + "\n")
    print("\n".join(lines))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("modules", nargs="*", help="modules of plan.toml (default: all)")
    p.add_argument("--lanes", type=int, default=2, help="modules mutated at once")
    p.add_argument("--report-only", action="store_true", help="rebuild RESULTS.md only")
    p.add_argument("--collect", metavar="DIR", type=Path,
                   help="store what the lanes under DIR (a stopped run's mutation-* "
                        "directory) had finished, marked partial")
    p.add_argument("--retest", action="store_true",
                   help="only run the stored survivors of MODULES again (after adding tests)")
    p.add_argument("--all", action="store_true",
                   help="run the mutants equivalent.toml lists too (by default they are "
                        "recorded as equivalent without being run)")
    p.add_argument("--resume", action="store_true",
                   help="run only the mutants a partial record of MODULES (--collect) did "
                        "not run, and store the whole")
    a = p.parse_args()
    if shutil.which("cosmic-ray", path=str(BIN)) is None:
        sys.exit("cosmic-ray is not installed: make mutation installs it "
                 "(requirements-mutation.txt)")
    plan = load_plan()
    load_equivalents()              # a malformed file fails before an hour of work
    RESULTS.mkdir(exist_ok=True)
    if a.collect:
        collect(a.collect)
    elif not a.report_only:
        modules = a.modules or list(plan["modules"])
        unknown = [m for m in modules if m not in plan["modules"]]
        if unknown:
            sys.exit(f"not in mutation/plan.toml: {', '.join(unknown)}")
        exclude = plan["operators"]["exclude"]
        with tempfile.TemporaryDirectory(prefix="mutation-") as tmp:
            lanes = []
            for k in range(max(1, a.lanes)):
                lane = Path(tmp) / f"lane{k}"
                copy_tree(lane)
                lanes.append(lane)
            free = list(lanes)

            parts: dict[str, list[dict]] = {}

            def job(module, shard):
                lane = free.pop()
                try:
                    # The tree and the plan as they are now: a test added during a
                    # long run counts for the modules that start after it.
                    copy_tree(lane)
                    build_twins(lane)
                    spec = load_plan()["modules"][module]
                    with fork_server(lane):
                        record = (retest(module, spec, lane, a.all) if a.retest else
                                  run_module(module, spec, exclude, lane, shard, a.resume,
                                             a.all))
                finally:
                    free.append(lane)
                with lock:
                    parts.setdefault(module, []).append(record)
                    if len(parts[module]) < shard[1]:
                        print(f"{module}: shard {shard[0] + 1} of {shard[1]} done, "
                              f"{record['wall_s'] / 60:.1f} min", flush=True)
                        return
                    record = merge(parts.pop(module))
                (RESULTS / f"{slug(module)}.json").write_text(json.dumps(record, indent=1))
                s = summarize(record, load_equivalents())
                print(f"{module}: {len(record['mutants'])} mutants, kill rate "
                      f"{s['rate']:.1f} %, {record['wall_s'] / 60:.1f} min", flush=True)

            lock = threading.Lock()
            jobs = []
            for m in modules:
                n = 1 if a.retest else int(plan["modules"][m].get("shards", 1))
                jobs += [(m, (k, n)) for k in range(n)]
            # The longest first (by the stored run's cost per shard), so the lanes
            # finish together.
            jobs.sort(key=lambda j: -expected_cost(j[0]) / j[1][1])
            with concurrent.futures.ThreadPoolExecutor(len(lanes)) as pool:
                for f in [pool.submit(job, *j) for j in jobs]:
                    f.result()
    write_report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
