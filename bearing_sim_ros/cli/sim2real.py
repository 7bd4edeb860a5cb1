"""``bearing-sim calibrate`` and ``bearing-sim benchmark-sim2real``."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import CliError


def _records(paths, what: str):
    """Real records from files and directories (CWRU names, or .npz/.csv/.wav with --rate...)."""
    from ..io.recordings import RecordingError, read_cwru, read_directory

    records = []
    try:
        for p in paths:
            path = Path(p)
            if path.is_dir():
                found, skipped = read_directory(path)
                for line in skipped:
                    print(f"bearing-sim: skipped {line}", file=sys.stderr)
                records += found
            elif path.exists():
                records.append(read_cwru(path))
            else:
                raise CliError(f"{what} {p!r}: no such file or directory")
    except RecordingError as exc:
        raise CliError(str(exc)) from None
    for r in records:
        if r.note:
            print(f"bearing-sim: {r.path}: {r.note}", file=sys.stderr)
    if not records:
        raise CliError(f"{what}: no readable records in {' '.join(map(str, paths))}")
    return records


def cmd_calibrate(args) -> int:
    """Calibrate a realistic preset against real records; write it with each value's source."""
    from ..diagnosis.calibrate import CalibrationError, calibrate, write_preset
    from ..rig.config import load_config

    from .benchmarks import _preset

    records = _records(args.recordings, "RECORDING")
    base = Path(args.base or _preset("cwru_realistic_12k.yaml"))
    if not base.is_file():
        raise CliError(f"--base {args.base!r}: no such file")
    out = Path(args.out)
    if not out.resolve().parent.is_dir():
        raise CliError(f"--out {args.out!r}: its directory does not exist")
    try:
        config, values = calibrate(records, load_config(base),
                                   log=lambda line: print(line, file=sys.stderr))
        write_preset(base, values, out, records)
    except CalibrationError as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"--out {args.out!r}: {exc.strerror or exc}") from None
    for v in values:
        print(f"{v.key:40} {v.value!r:>12}   {v.source}")
    print(f"wrote {out} ({len(values)} values calibrated from {len(records)} records; "
          f"every other value as in {base})", file=sys.stderr)
    return 0


def _with_seed(text: str, seed: int) -> str:
    """Design YAML text with its top-level ``seed`` set to ``seed`` (added if absent)."""
    import re

    line = f"seed: {int(seed)}"
    if re.search(r"^seed:.*$", text, flags=re.M):
        return re.sub(r"^seed:.*$", line, text, count=1, flags=re.M)
    return text.rstrip("\n") + "\n" + line + "\n"


def _score_design(design, out: Path, args, real, label: str) -> tuple[dict, int, int]:
    """Make (or reuse) one design's dataset, train both pipelines, score them:
    ({pipeline: {column: Scores}}, training runs, held-out runs)."""
    from ..datasets.engine import EngineError, run_design
    from ..diagnosis import sim2real
    from ..rig.config import loads

    try:
        summary = run_design(design, out, workers=args.workers, scheduler=args.scheduler,
                             progress=not args.quiet)
    except EngineError as exc:
        raise CliError(str(exc)) from None
    if summary.failed:
        raise CliError(f"{summary.failed} runs of the design failed; see {out / 'manifest.csv'}")
    print(f"dataset {out}: {summary.runs} runs ({summary.skipped} reused)", file=sys.stderr)
    base = loads(design.runs[0].base_yaml)
    train, test = sim2real.load_rig_runs(out, base)
    if not train or not test:
        raise CliError(f"the design {label} needs a train and a test split")
    results = {}
    for pipeline in sim2real.PIPELINES:
        print(f"training {pipeline} on {len(train)} rig runs ...", file=sys.stderr)
        model = sim2real.train(pipeline, train)
        results[pipeline] = {"rig held out": sim2real.score(model, pipeline, test),
                             "real": sim2real.score(model, pipeline, real)}
    return results, len(train), len(test)


def cmd_benchmark_sim2real(args) -> int:
    """Train the reference pipelines on the design's dataset; score on held-out rig and real.

    With ``--seeds K`` the design is also made with its seed + 1 ... + K - 1 (other
    installations and noise, the same grid), each dataset beside the first
    (``OUT_seedN``), and the rates over the K seeds are printed: one seed's figures
    move by several records.
    """
    from ..datasets.design import DesignError, load_design, loads_design
    from ..diagnosis import sim2real

    if args.seeds < 1:
        raise CliError(f"--seeds {args.seeds}: must be at least 1")
    records = _records([args.real], "--real")
    design = load_design(args.design)
    out = Path(args.out or Path("data") / f"sim2real_{Path(args.design).stem}")
    if not out.resolve().parent.is_dir():
        raise CliError(f"--out {str(out)!r}: its parent directory does not exist")
    real = [sim2real.from_recording(r) for r in records]
    results, n_train, n_test = _score_design(design, out, args, real, args.design)
    anchors = {}
    if not args.no_anchor:
        for pipeline in sim2real.PIPELINES:
            anchors[pipeline] = sim2real.anchor(records, pipeline)
            results[pipeline]["anchor (real, other size)"] = anchors[pipeline]
    print(f"trained on {n_train} rig runs of {args.design}; held-out rig: {n_test} runs "
          f"(other installations); real: {len(real)} records in {args.real}")
    print(sim2real.format_table(results))
    if args.verbose:
        for pipeline, res in results.items():
            for name, label, pred in res["real"].verdicts:
                if label != pred:
                    print(f"  {pipeline}: {name}: {label} -> {pred}")
    if args.seeds > 1:
        import yaml

        first = int(yaml.safe_load(design.text).get("seed", 0))    # as the design read it
        per_seed = {first: results}
        for seed in range(first + 1, first + args.seeds):
            try:
                other = loads_design(_with_seed(design.text, seed), Path(args.design))
            except DesignError as exc:
                raise CliError(str(exc)) from None
            per_seed[seed], _, _ = _score_design(other, out.with_name(f"{out.name}_seed{seed}"),
                                                 args, real, f"{args.design} (seed {seed})")
        print(f"over {args.seeds} design seeds ({', '.join(map(str, per_seed))}):")
        print(sim2real.format_spread(per_seed, anchors))
    return 0


def cmd_benchmark_tasks(args) -> int:
    """The standard tasks' baseline table."""
    from ..diagnosis import sim2real, tasks

    names = args.task or list(tasks.TASKS)
    real = None
    if args.real:
        real = [sim2real.from_recording(r) for r in _records([args.real], "--real")]
    results = {}
    for name in names:
        try:
            design = tasks.design_path(name)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        out = Path(args.out or "data") / f"task_{name}"
        if not out.resolve().parent.is_dir():
            raise CliError(f"--out {args.out!r}: no such directory")
        print(f"task {name}: {tasks.TASKS[name][1]} ({design.name} -> {out})", file=sys.stderr)
        try:
            results[name] = tasks.run_task(design, out, workers=args.workers,
                                           scheduler=args.scheduler,
                                           real=real if name == "sim2real" else None,
                                           progress=not args.quiet)
        except (RuntimeError, ValueError) as exc:
            raise CliError(str(exc)) from None
    print(tasks.format_tasks(results))
    return 0
