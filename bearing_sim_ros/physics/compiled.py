"""Compiled functions that cost nothing until they run, and run ahead-of-time builds.

numba's import and its first load from the cache take some 0.4 s of a
process's start-up, which is most of the time a short run or a new node
waits for its first block. Two things here avoid it:

* :func:`lazy_njit` is a decorator like ``numba.njit`` that imports and
  compiles nothing until a decorated function is first called. Then every
  deferred function of that module becomes its numba dispatcher at once (and
  the module's globals point at the dispatchers), so jitted functions that
  call one another compile as before.
* An entry point listed in :data:`ENTRY_POINTS` may have an ahead-of-time
  twin, built by ``python -m bearing_sim_ros.physics.aot`` with numba's pycc
  into an extension module beside its source, compiled for this machine's
  CPU as the JIT is. The module's name carries a hash of that source and of
  the CPU, so a build is used only for the exact code it was built from, on
  the kind of CPU it was built on. A call whose arguments have exactly the compiled types goes to
  the twin; any other call goes to the JIT, which compiles what it needs.
  ``BEARING_SIM_NO_AOT=1`` in the environment ignores the twins.

Both paths compile the same Python source with the same options and give the
same numbers to the last bit (``test/test_compiled.py``).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import sys
import threading
from pathlib import Path

import numpy as np

__all__ = ["lazy_njit", "ENTRY_POINTS", "NO_AOT", "aot_name", "aot_dirs", "materialize",
           "make_guard", "source_key", "twin_path"]

#: module -> {function: numba signature} of the entry points built ahead of time. The
#: arrays are C-contiguous ("::1"), as the callers make them.
ENTRY_POINTS = {
    "bearing_sim_ros.physics.kernel": {
        "advance": "i8(f8[::1], f8[::1], f8[::1], f8, f8[::1], f8[::1], f8[::1], f8[::1], "
                   "f8[::1], i8, f8[::1], f8[::1], i8[::1], i8[::1], f8[::1], f8[::1], "
                   "f8[::1], f8[::1], f8[::1], f8[::1], f8, f8[:, ::1], f8[:, :, ::1], "
                   "i8[::1], f8[:, ::1])",
        "rhs_forces": "UniTuple(f8[::1], 2)(f8[::1], f8, f8, f8, f8, f8[::1], i8, f8[::1], "
                      "f8[::1], f8[::1], f8[::1])",
    },
    "bearing_sim_ros.physics.path": {
        "_transmit": "void(f8[:, ::1], f8[:, :, ::1], i8[::1], i8[:, ::1], f8[::1], f8[::1], "
                     "f8, f8, f8, f8, f8, f8, f8[::1], f8[:, ::1], f8[:, ::1], "
                     "f8[:, :, :, ::1], f8[:, :, ::1], f8[:, ::1])",
    },
    "bearing_sim_ros.physics.background": {
        "_lines": "void(i8, f8[:, ::1], f8, f8[:, :, ::1], f8[:, ::1], i8, f8[:, :, ::1], "
                  "f8[::1], f8[:, ::1], f8, f8[:, ::1], f8[:, ::1], f8, f8[:, ::1])",
    },
    "bearing_sim_ros.physics.filters": {
        "_sosfilt": "void(f8[:, ::1], f8[:, ::1], f8[:, :, ::1], f8[:, ::1])",
        "_ar1": "void(f8, f8[:, ::1], f8[::1], f8[:, ::1])",
    },
}

#: How ``aot.py`` builds a twin; raised when that changes, so that twins built the old
#: way are rebuilt (2: the entry points' own options, ``error_model`` above all, apply).
AOT_BUILD = 2

#: Set (to anything) to ignore the ahead-of-time builds and JIT-compile everything.
NO_AOT = "BEARING_SIM_NO_AOT"

_LOCK = threading.RLock()
_DEFERRED: dict[str, list["_Deferred"]] = {}      # module -> its deferred functions


def _split_args(signature: str) -> list[str]:
    """The argument types of ``ret(a, b[:, ::1], ...)``: the last bracket, split at its
    top-level commas.

    >>> _split_args("UniTuple(f8[::1], 2)(f8[:, ::1],i8, f8)")
    ['f8[:, ::1]', 'i8', 'f8']
    """
    depth, args, current = 0, [], ""
    for ch in reversed(signature.rstrip()):
        if ch in "])":
            depth += 1
            if depth == 1:
                continue                          # the closing bracket of the arguments
        elif ch in "[(":
            depth -= 1
            if depth == 0:
                break                             # its opening bracket: done
        elif ch == "," and depth == 1:
            args.append(current)
            current = ""
            continue
        current = ch + current
    args.append(current)
    return [a.strip() for a in reversed(args) if a.strip()]


_SCALARS = {"f8": (float, np.float64), "i8": (int, np.int64)}
_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64)}


def make_guard(signature: str):
    """A predicate: do these arguments have exactly the types of ``signature``?

    Arrays must match dtype, dimensions and C order, and be writable (the
    compiled code writes some in place); scalars must be exactly int or float
    (a bool is not an int here, nor an int a float: the JIT would compile
    other code for them).

    >>> g = make_guard("i8(f8[::1], i8, f8)")
    >>> g((np.zeros(3), 2, 1.0)), g((np.zeros(3), 2, 1)), g((np.zeros(6)[::2], 2, 1.0))
    (True, False, False)
    """
    arrays, scalars = [], []
    specs = _split_args(signature)
    for k, spec in enumerate(specs):
        base = spec.split("[")[0]
        if "[" in spec:
            arrays.append((k, _DTYPES[base], spec.count(",") + 1))
        else:
            scalars.append((k, _SCALARS[base]))
    count = len(specs)

    def guard(args) -> bool:
        if len(args) != count:
            return False
        for k, want in scalars:
            if type(args[k]) not in want:
                return False
        for k, dtype, ndim in arrays:
            value = args[k]
            # flags.carray: C-contiguous, aligned and writeable, read in one look.
            if not (type(value) is np.ndarray and value.dtype == dtype
                    and value.ndim == ndim and value.flags.carray):
                return False
        return True
    return guard


@functools.lru_cache(maxsize=1)
def cpu_identity() -> str:
    """What this machine's CPU is, as far as compiled code cares: its model and feature
    flags (``/proc/cpuinfo`` on Linux; elsewhere only the machine type). Read, not probed:
    loading a twin must not import numba or llvmlite."""
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        text = ""
    fields = {}
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key in ("vendor_id", "cpu family", "model", "model name", "flags", "Features",
                   "CPU implementer", "CPU part") and key not in fields:
            fields[key] = " ".join(sorted(value.split())) if key in ("flags", "Features") \
                else value.strip()
    return f"{platform.machine()}; {sorted(fields.items())}"


def source_key(path) -> str:
    """Hash of the source file at ``path`` and of what its twin depends on (16 hex digits):
    numpy's major version, the interpreter, and this machine's CPU, since the twin is
    compiled for it (``aot.py``) and may not run, or not run as fast, on another."""
    h = hashlib.sha256(Path(path).read_bytes())
    h.update(f"numpy {np.__version__.split('.')[0]}; {sys.implementation.cache_tag}".encode())
    h.update(cpu_identity().encode())
    h.update(f"build {AOT_BUILD}".encode())
    return h.hexdigest()[:16]


def aot_name(module_name: str, path) -> str:
    """The extension module name of ``module_name``'s twin: ``_<stem>_aot_<key>``."""
    return f"_{module_name.rpartition('.')[2]}_aot_{source_key(path)}"


def aot_dirs(path) -> list[Path]:
    """Where a twin may live: beside the source, else numba's cache directory."""
    dirs = [Path(path).resolve().parent]
    if os.environ.get("NUMBA_CACHE_DIR"):
        dirs.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    return dirs


def twin_path(module_name: str, path):
    """The Path of the twin built from the source at ``path`` of ``module_name``, or None."""
    name = aot_name(module_name, path)
    for folder in aot_dirs(path):
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            if (folder / (name + suffix)).is_file():
                return folder / (name + suffix)
    return None


def _load_aot(module_name: str):
    module = sys.modules[module_name]
    candidate = twin_path(module_name, module.__file__)
    if candidate is None:
        return None
    spec = importlib.util.spec_from_file_location(candidate.name.split(".")[0], candidate)
    try:
        ext = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(ext)
    except ImportError:
        return None                          # a build for another platform: use the JIT
    return ext


_EXTENSIONS: dict[str, object] = {}        # module -> its loaded twin (None: none)


def _extension(module_name: str):
    """The twin of a module, loaded once per process for all its entry points."""
    with _LOCK:
        if module_name not in _EXTENSIONS:
            _EXTENSIONS[module_name] = _load_aot(module_name)
        return _EXTENSIONS[module_name]


class _Deferred:
    """A function compiled by numba on first use, or run from its ahead-of-time twin."""

    def __init__(self, func, options: dict):
        functools.update_wrapper(self, func)
        self.py_func = func
        self.options = options
        self.module = func.__module__
        self._jit = None
        self._aot = None
        self._aot_looked = False
        self._guard = None
        #: calls that went to the ahead-of-time twin and to the JIT
        self.aot_calls = 0
        self.jit_calls = 0

    @property
    def entry_point(self) -> bool:
        return self.__name__ in ENTRY_POINTS.get(self.module, {})

    @property
    def dispatcher(self):
        """The numba dispatcher (compiled, or loaded from numba's cache, on first use)."""
        if self._jit is None:
            materialize(self.module)
        return self._jit

    @property
    def aot(self):
        """The ahead-of-time twin, or None (not built, or built from other source)."""
        if not self._aot_looked:
            with _LOCK:
                if not self._aot_looked:
                    if self.entry_point and not os.environ.get(NO_AOT):
                        ext = _extension(self.module)
                        self._aot = getattr(ext, self.__name__, None) if ext else None
                        self._guard = make_guard(ENTRY_POINTS[self.module][self.__name__])
                    self._aot_looked = True
        return self._aot

    def __call__(self, *args):
        aot = self.aot
        if aot is not None and self._guard(args):
            self.aot_calls += 1
            return aot(*args)
        self.jit_calls += 1
        return self.dispatcher(*args)

    def __getattr__(self, name):
        # numba's dispatcher API (signatures, overloads, ...), compiled on demand.
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.dispatcher, name)

    def __repr__(self) -> str:
        return f"<deferred numba function {self.module}.{self.__name__}>"

    def __reduce__(self):
        return _resolve, (self.module, self.__name__)


def _resolve(module_name: str, name: str):
    """What a pickled deferred function is on the other side: the module's own."""
    return getattr(importlib.import_module(module_name), name)


def materialize(module_name: str) -> None:
    """Make every deferred function of a module its numba dispatcher, and rebind the
    module's globals to them (entry points keep their wrapper, which picks a path)."""
    with _LOCK:
        pending = [d for d in _DEFERRED.get(module_name, ()) if d._jit is None]
        if not pending:
            return
        from numba import njit
        module = sys.modules[module_name]
        for d in pending:
            d._jit = njit(**d.options)(d.py_func)
        for d in pending:
            if not d.entry_point:
                setattr(module, d.__name__, d._jit)


def lazy_njit(**options):
    """``numba.njit(**options)``, deferred until the function is first called."""
    def decorate(func):
        d = _Deferred(func, options)
        with _LOCK:
            _DEFERRED.setdefault(func.__module__, []).append(d)
        return d
    return decorate
