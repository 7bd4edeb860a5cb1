"""Build the ahead-of-time twins of the compiled entry points.

    python -m bearing_sim_ros.physics.aot          # build what is missing or stale
    python -m bearing_sim_ros.physics.aot --check  # say what is built, build nothing

Each module of :data:`compiled.ENTRY_POINTS` gets one extension module
``_<stem>_aot_<hash>`` beside its source (or in ``NUMBA_CACHE_DIR`` when that
folder is read-only), compiled by numba's pycc from the same Python source and
options as the JIT, for this machine's CPU as the JIT compiles (for a generic
CPU of the platform the kernel ran some 25 % slower than the JIT once its
helpers were inlined). The twin's name hashes the CPU's model and flags too
(``compiled.cpu_identity``), so a build copied to another kind of CPU is not
loaded there, and that machine takes the JIT until it builds its own. Builds of earlier source are
removed. It takes some 10 s and a C compiler; without one the rig still runs,
on the JIT, and only its start-up is slower (``make aot``, which ``make run``,
``make test`` and ``make bench`` run first).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

from .compiled import ENTRY_POINTS, _Deferred, aot_dirs, aot_name, twin_path

__all__ = ["build", "built", "main"]


def _target_dir(source: Path) -> Path:
    for folder in aot_dirs(source):
        if os.access(folder, os.W_OK) or not folder.exists():
            return folder
    raise PermissionError(f"no writable folder for the compiled twin of {source}: "
                          f"{', '.join(str(d) for d in aot_dirs(source))}")


def built(module_name: str) -> Path | None:
    """The current twin of ``module_name`` on disk, or None."""
    return twin_path(module_name, importlib.import_module(module_name).__file__)


#: The JIT options that change the generated code and that pycc must be given too.
CODE_OPTIONS = ("error_model", "boundscheck")
#: Options that do not: ``inline`` is the callee's, which pycc honours as the JIT does.
OTHER_OPTIONS = ("cache", "inline")


def _flag_options(entry: dict, seen: dict, name: str) -> dict:
    """The code options of one entry point, which must agree with the module's others."""
    unknown = sorted(set(entry) - set(CODE_OPTIONS) - set(OTHER_OPTIONS))
    if unknown:
        raise ValueError(f"{name}: option {unknown[0]!r} is not passed to pycc (only "
                         f"{', '.join(CODE_OPTIONS)} are); the twin would differ from the JIT")
    mine = {k: v for k, v in entry.items() if k in CODE_OPTIONS}
    if seen and mine != seen:
        raise ValueError(f"{name}: options {mine} differ from the module's other entry "
                         f"points' {seen}; pycc builds a module with one set")
    return mine


@contextlib.contextmanager
def _entry_flags(options: dict):
    """Compile pycc's exports with the JIT's options.

    pycc builds every export with default flags, whose ``error_model='python'``
    checks each division for zero and so keeps the compiler from vectorising
    the loops (the kernel ran some 25 % slower than its JIT). Its compiler
    module makes its flags from ``Flags()``; for the build, that name gives
    flags with these options set.
    """
    from numba.pycc import compiler

    base = compiler.Flags

    class EntryFlags(base):
        def __init__(self, *args, **kw):
            super().__init__(*args, **kw)
            for key, value in options.items():
                setattr(self, key, value)

    compiler.Flags = EntryFlags
    try:
        yield
    finally:
        compiler.Flags = base


def build(module_name: str) -> Path:
    """Compile the twin of ``module_name``'s entry points; returns its path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # pycc's own deprecation notice
        from numba.pycc import CC

    module = importlib.import_module(module_name)
    source = Path(module.__file__)
    name = aot_name(module_name, source)
    folder = _target_dir(source)
    folder.mkdir(parents=True, exist_ok=True)
    cc = CC(name)
    cc.verbose = False
    import llvmlite.binding as llvm

    cc.target_cpu = llvm.get_host_cpu_name()     # what numba's JIT targets here too
    options = {}
    for func, signature in ENTRY_POINTS[module_name].items():
        deferred = getattr(module, func)
        if not isinstance(deferred, _Deferred):
            raise TypeError(f"{module_name}.{func} is not a lazy_njit function")
        options = _flag_options(deferred.options, options, f"{module_name}.{func}")
        cc.export(func, signature)(deferred.py_func)
    # Compile in a scratch folder and move the result in whole: a reader never sees a
    # half-written extension, and a failed build leaves nothing behind.
    with tempfile.TemporaryDirectory(dir=folder) as scratch, _entry_flags(options):
        cc.output_dir = scratch
        cc.compile()
        made = [p for p in Path(scratch).iterdir() if p.name.startswith(name + ".")]
        if len(made) != 1:
            raise RuntimeError(f"pycc made {[p.name for p in made]} for {name}")
        target = folder / made[0].name
        os.replace(made[0], target)
    stem = name.rsplit("_", 1)[0] + "_"
    for old in folder.glob(stem + "*"):          # twins of earlier source
        if old != target and old.name.split(".")[0] != name:
            old.unlink(missing_ok=True)
    return target


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bearing_sim_ros.physics.aot",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="report which twins are current, build nothing (exit 1 if any "
                             "is missing)")
    args = parser.parse_args(argv)
    missing = 0
    for module_name in ENTRY_POINTS:
        path = built(module_name)
        if path is not None:
            print(f"{module_name}: current ({path})")
            continue
        if args.check:
            print(f"{module_name}: not built for this source")
            missing += 1
            continue
        start = time.perf_counter()
        try:
            path = build(module_name)
        except Exception as exc:  # noqa: BLE001 - the JIT still works; say why and go on
            print(f"{module_name}: not built ({type(exc).__name__}: {exc}); the JIT will "
                  "compile it at first use", file=sys.stderr)
            missing += 1
            continue
        print(f"{module_name}: built {path.name} in {time.perf_counter() - start:.1f} s")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
