"""The deferred JIT and the ahead-of-time twins: same numbers, right path, no numba at start.

``make test`` builds the twins first (``make aot``) and sets
BEARING_SIM_REQUIRE_AOT, so there a missing or stale build fails here rather
than leaving these comparisons unrun.
"""

import importlib.machinery
import os
import pickle
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.physics import filters
from bearing_sim_ros.physics import aot
from bearing_sim_ros.physics import compiled
from bearing_sim_ros.physics import background, kernel, path
from bearing_sim_ros.rig.session import Session, concatenate

from conftest import ROOT, load_config
from timing import bound

CONFIGS = ["paper_jis6306", "outer_jis6306", "ball_jis6306", "combined_jis6306",
           "healthy_jis6306", "cwru_6205_de_12k", "cwru_realistic_12k"]
ENTRIES = [getattr(module, name) for module in (kernel, path, background, filters)
           for name in compiled.ENTRY_POINTS[module.__name__]]


def twins_built() -> bool:
    return all(aot.built(m) is not None for m in compiled.ENTRY_POINTS)


#: BEARING_SIM_NO_AOT=1 make test: the rig ignores the twins, so nothing here may use them.
NO_TWINS = bool(os.environ.get(compiled.NO_AOT))

needs_twins = pytest.mark.skipif(
    NO_TWINS or (not twins_built() and not os.environ.get("BEARING_SIM_REQUIRE_AOT")),
    reason="BEARING_SIM_NO_AOT is set" if NO_TWINS else
    "no ahead-of-time build for this source (make aot)")


def test_make_test_has_current_twins():
    if os.environ.get("BEARING_SIM_REQUIRE_AOT"):
        for module in compiled.ENTRY_POINTS:
            assert aot.built(module) is not None, f"{module}: run make aot"
    else:
        pytest.skip("not under make test")


@pytest.fixture
def jit_only(monkeypatch):
    """Every entry point goes to numba's JIT, as without a build."""
    for d in ENTRIES:
        monkeypatch.setattr(d, "_aot", None)
        monkeypatch.setattr(d, "_aot_looked", True)


def run(name, seconds, speed=None):
    session = Session(load_config(ROOT / "config" / f"{name}.yaml"))
    blocks = list(session.run(seconds / 2))
    if speed is not None:
        session.set_speed(speed)                 # a ramp: the speed changes every sample
    blocks += list(session.run(seconds / 2))
    return concatenate(blocks)


@needs_twins
@pytest.mark.parametrize("name", CONFIGS)
def test_the_twin_gives_the_jits_numbers_to_the_last_bit(name, monkeypatch):
    calls = kernel.advance.aot_calls
    built = run(name, 0.4, speed=250.0)
    assert kernel.advance.aot_calls > calls                  # it did take the twin
    with monkeypatch.context() as m:
        for d in ENTRIES:
            m.setattr(d, "_aot", None)
            m.setattr(d, "_aot_looked", True)
        jit_calls = kernel.advance.jit_calls
        jitted = run(name, 0.4, speed=250.0)
        assert kernel.advance.jit_calls > jit_calls
    assert built.keys() == jitted.keys()
    for channel in built:
        assert np.array_equal(built[channel], jitted[channel]), channel


@needs_twins
def test_the_filter_twin_matches_the_jit():
    from scipy import signal
    sos = signal.butter(8, 2400, fs=48000, output="sos")
    x = np.random.default_rng(5).normal(size=(960, 16))
    zi_a, zi_j = np.ones((4, 2, 16)), np.ones((4, 2, 16))
    y_aot, y_jit = np.empty_like(x), np.empty_like(x)
    before = filters._sosfilt.aot_calls
    filters._sosfilt(sos, x, zi_a, y_aot)
    assert filters._sosfilt.aot_calls == before + 1
    filters._sosfilt.dispatcher(sos, x, zi_j, y_jit)
    assert np.array_equal(y_aot, y_jit) and np.array_equal(zi_a, zi_j)


@needs_twins
def test_arguments_of_other_types_go_to_the_jit_and_agree():
    session = Session(load_config(ROOT / "config" / "paper_jis6306.yaml"))
    model = session.model
    y = np.linspace(-1e-5, 1e-5, 12)
    args = [y, 0.3, 0.1, 300.0, 0.0, model.params, model.ball_count, model.ball_cos,
            model.ball_sin, np.zeros(model.ball_count), np.zeros(model.ball_count)]
    a0, j0 = kernel.rhs_forces.aot_calls, kernel.rhs_forces.jit_calls
    exact = kernel.rhs_forces(*args)
    assert (kernel.rhs_forces.aot_calls, kernel.rhs_forces.jit_calls) == (a0 + 1, j0)
    strided = list(args)
    strided[0] = np.repeat(y, 2)[::2]                        # not contiguous
    other = kernel.rhs_forces(*strided)
    intw = list(args)
    intw[3] = 300                                            # an int where a float goes
    third = kernel.rhs_forces(*intw)
    assert kernel.rhs_forces.jit_calls == j0 + 2
    for got in (other, third):
        assert all(np.array_equal(g, e) for g, e in zip(got, exact))


@needs_twins
def test_the_twin_is_compiled_with_the_jits_error_model():
    """A division by zero gives inf in both, as error_model='numpy' has it; pycc's default
    ('python') would raise ZeroDivisionError in the twin, and check every division,
    which kept its loops from vectorising (the kernel ran some 25 % slower)."""
    session = Session(load_config(ROOT / "config" / "paper_jis6306.yaml"))
    model = session.model
    p = model.params.copy()
    p[kernel.P["m_right"]] = 0.0                             # dy[6] = force / 0
    nb = model.ball_count
    args = [np.full(12, 1e-6), 0.3, 0.1, 300.0, 0.0, p, nb, model.ball_cos, model.ball_sin,
            np.zeros(nb), np.zeros(nb)]
    assert kernel.rhs_forces.aot is not None
    twin = kernel.rhs_forces.aot(*args)
    jit = kernel.rhs_forces.dispatcher(*args)
    assert not np.isfinite(twin[0][6]) and not np.isfinite(jit[0][6])
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(twin, jit))


def test_the_twin_build_takes_the_entry_points_code_options():
    assert aot._flag_options({"cache": True, "error_model": "numpy", "inline": "always"}, {},
                             "m.f") == {"error_model": "numpy"}
    with pytest.raises(ValueError, match="'fastmath' is not passed to pycc"):
        aot._flag_options({"fastmath": True}, {}, "m.f")
    with pytest.raises(ValueError, match="m.g: options .* differ"):
        aot._flag_options({"error_model": "python"}, {"error_model": "numpy"}, "m.g")
    from numba.pycc import compiler
    base = compiler.Flags
    with aot._entry_flags({"error_model": "numpy"}):
        assert compiler.Flags().error_model == "numpy"
    assert compiler.Flags is base and base().error_model == "python"


def test_without_a_build_the_rig_runs_on_the_jit(jit_only):
    # Without any build (the fixture hides it) the rig runs, on numba's dispatchers.
    data = run("paper_jis6306", 0.1)
    assert data["right/accel"].shape == (4800, 2) and np.all(np.isfinite(data["right/accel"]))
    assert kernel.advance.jit_calls > 0
    assert type(kernel._rhs).__name__ == "CPUDispatcher"     # rebound once materialised
    assert isinstance(kernel.advance, compiled._Deferred)    # entry points keep choosing


def test_a_build_belongs_to_its_exact_source(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("x = 2\n")
    assert compiled.source_key(a) != compiled.source_key(b)
    b.write_text("x = 1\n")
    assert compiled.source_key(a) == compiled.source_key(b)
    assert compiled.aot_name("pkg.kernel", a) == f"_kernel_aot_{compiled.source_key(a)}"


def test_guards_check_every_argument():
    g = compiled.make_guard("i8(f8[::1], i8[::1], f8[:, ::1], i8, f8)")
    ok = (np.zeros(3), np.zeros(2, np.int64), np.zeros((2, 3)), 4, 0.5)
    assert g(ok)
    bad = [
        (np.zeros(3, np.float32),) + ok[1:],                     # dtype
        ok[:1] + (np.zeros(2, np.int32),) + ok[2:],
        ok[:2] + (np.zeros((3, 2)).T,) + ok[3:],                  # Fortran order
        ok[:2] + (np.zeros(6),) + ok[3:],                         # dimensions
        ok[:3] + (True, 0.5),                                     # a bool is not an int
        ok[:3] + (np.int64(4), np.float64(0.5)),                  # numpy scalars are fine
        ok[:4],                                                   # too few
        ok + (1.0,),                                              # too many
    ]
    assert [g(b) for b in bad] == [False, False, False, False, False, True, False, False]
    frozen = np.zeros(3)
    frozen.flags.writeable = False
    assert not g((frozen,) + ok[1:])                              # written in place
    unaligned = np.frombuffer(bytearray(8 * 3 + 1), dtype=np.float64, count=3, offset=1)
    assert unaligned.flags.c_contiguous and unaligned.flags.writeable
    assert not g((unaligned,) + ok[1:])                           # misaligned doubles
    assert not g(ok[:1] + (np.zeros(4, np.int64)[::2],) + ok[2:])  # strided


def test_deferred_functions_pickle_as_themselves():
    assert pickle.loads(pickle.dumps(kernel.advance)) is kernel.advance


def fresh(code, **env):
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=dict(os.environ, **env), timeout=bound(300))
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


FIRST_BLOCK = (
    "import sys\n"
    "from bearing_sim_ros.rig.config import load_config\n"
    "from bearing_sim_ros.rig.session import Session\n"
    "from bearing_sim_ros.physics import background, kernel, path\n"
    "Session(load_config('config/{name}.yaml')).advance()\n"
    "print('numba' in sys.modules, *(f.aot_calls + 10 * f.jit_calls for f in\n"
    "      (kernel.advance, path._transmit, background._lines)))\n")


@needs_twins
def test_a_first_block_never_imports_numba():
    assert fresh(FIRST_BLOCK.format(name="paper_jis6306")) == ["False", "1", "0", "0"]
    # With every realism mechanism: the transmission path and the background too.
    assert fresh(FIRST_BLOCK.format(name="cwru_realistic_12k")) == ["False", "1", "1", "1"]


def test_without_the_builds_the_jit_does_the_work():
    assert fresh(FIRST_BLOCK.format(name="cwru_realistic_12k"), BEARING_SIM_NO_AOT="1") == \
        ["True", "10", "10", "10"]


def test_twins_are_looked_for_beside_the_source_and_in_numbas_cache(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert compiled.aot_dirs(kernel.__file__) == [Path(kernel.__file__).resolve().parent]
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert compiled.aot_dirs(kernel.__file__) == [Path(kernel.__file__).resolve().parent,
                                                  tmp_path]


def test_a_twin_that_will_not_load_means_the_jit(monkeypatch, tmp_path):
    source = tmp_path / "fake_kernel.py"
    source.write_text("x = 1\n")
    module = types.ModuleType("fake_kernel")
    module.__file__ = str(source)
    monkeypatch.setitem(sys.modules, "fake_kernel", module)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert compiled._load_aot("fake_kernel") is None                  # none built
    name = compiled.aot_name("fake_kernel", source)
    junk = tmp_path / "cache" / (name + importlib.machinery.EXTENSION_SUFFIXES[0])
    junk.parent.mkdir()
    junk.write_bytes(b"not an extension module")                      # another platform's
    assert compiled._load_aot("fake_kernel") is None


@pytest.mark.skipif(NO_TWINS, reason="BEARING_SIM_NO_AOT is set: no twin is looked for")
def test_a_deferred_function_looks_for_its_twin_once(monkeypatch):
    looked = []
    real = compiled._load_aot
    monkeypatch.setattr(compiled, "_load_aot", lambda m: looked.append(m) or real(m))
    monkeypatch.setattr(compiled, "_EXTENSIONS", {})
    d = compiled._Deferred(kernel.rhs_forces.py_func, {"cache": True})
    first = d.aot
    guard = d._guard
    assert d.aot is first and d._guard is guard and looked == [kernel.__name__]
    # The module's other entry point shares the loaded twin: no second load.
    other = compiled._Deferred(kernel.advance.py_func, {"cache": True})
    assert (other.aot is None) == (first is None) and looked == [kernel.__name__]
    # numba's dispatcher API is reachable through the wrapper (compiled on demand).
    assert isinstance(kernel.advance.signatures, list)
    with pytest.raises(AttributeError):
        kernel.advance.__no_such_dunder__
