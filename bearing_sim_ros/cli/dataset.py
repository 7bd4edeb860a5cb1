"""``bearing-sim dataset``: a design run on Dask."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import CliError


def cmd_dataset(args) -> int:
    """Run a dataset design on Dask; exit 1 if any run failed (the manifest says which)."""
    from ..datasets.design import load_design
    from ..datasets.engine import EngineError, run_design

    if args.workers is not None and args.workers < 1:
        raise CliError(f"--workers {args.workers}: must be >= 1")
    design = load_design(args.design)          # DesignError: one line, exit 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {args.out!r}: exists and is not a directory")
    if not out.resolve().parent.is_dir():
        raise CliError(f"--out {args.out!r}: its parent directory does not exist")
    try:
        summary = run_design(design, out, workers=args.workers, scheduler=args.scheduler,
                             progress=not args.quiet)
    except EngineError as exc:
        raise CliError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"bearing-sim: interrupted; the finished runs are kept in {out} (the manifest "
              "marks the rest pending); run the same command to resume", file=sys.stderr)
        return 130
    print(f"{summary.runs} runs in {out}: {summary.ok} ok, {summary.failed} failed, "
          f"{summary.skipped} already there; {summary.simulated:g} s simulated in "
          f"{summary.wall:.1f} s ({summary.rate:.1f} simulated s per wall s"
          + (f", {summary.workers} workers)" if summary.workers else ")"), file=sys.stderr)
    if summary.failed:
        print(f"bearing-sim: {summary.failed} runs failed; see the error column of "
              f"{out / 'manifest.csv'}", file=sys.stderr)
        return 1
    return 0


def _engine_options(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", "-j", type=int, metavar="N",
                   help="local Dask worker processes (default: one per core)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: "
                        "$DASK_SCHEDULER_ADDRESS, else a LocalCluster on 127.0.0.1)")


def _rule(text):
    from ..datasets.splits import SplitError, SplitRule

    if not text:
        return None
    try:
        return SplitRule.parse(text)
    except SplitError as exc:
        raise CliError(str(exc)) from None


def cmd_dataset_export(args) -> int:
    """Windows of a dataset as Parquet shards (``bearing-sim dataset export``)."""
    import warnings

    from ..datasets.export import export_parquet
    from ..datasets.splits import LeakWarning, SplitError
    from ..datasets.windows import WindowError

    if args.format != "parquet":
        raise CliError(f"--format {args.format!r}: parquet")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LeakWarning)
        rule = _rule(args.split)
    for w in caught:
        print(f"bearing-sim: warning: {w.message}", file=sys.stderr)
    last = [0.0]

    def progress(split, i, n):
        import time
        now = time.monotonic()
        if args.quiet or (now - last[0] < 5.0 and i < n):
            return
        last[0] = now
        print(f"export {split}: {i} of {n} windows", file=sys.stderr, flush=True)
    try:
        counts = export_parquet(args.dataset, args.out, length=args.windows, hop=args.hop,
                                channels=tuple(args.channels), rule=rule,
                                normalise=args.normalise, transform=args.transform,
                                progress=progress)
    except (WindowError, SplitError) as exc:
        raise CliError(str(exc)) from None
    total = sum(counts.values())
    print(f"{total} windows of {args.windows} samples in {args.out}: "
          + ", ".join(f"{s} {n}" for s, n in counts.items()), file=sys.stderr)
    return 0


def cmd_dataset_check(args) -> int:
    """Audit a dataset's splits; exit 1 if anything leaks."""
    import warnings

    from ..datasets.export import audit, format_audit
    from ..datasets.splits import LeakWarning, SplitError
    from ..datasets.windows import WindowError

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LeakWarning)
        rule = _rule(args.split)
    for w in caught:
        print(f"bearing-sim: warning: {w.message}", file=sys.stderr)
    try:
        result = audit(args.dataset, rule, args.windows, args.hop)
    except (WindowError, SplitError) as exc:
        raise CliError(str(exc)) from None
    print(format_audit(result, args.dataset, args.split or "design"))
    return 1 if result["leaks"] else 0
