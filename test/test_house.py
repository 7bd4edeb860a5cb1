"""The house: rooms named for what they do, each importing only the rooms below it.

Checked against the real imports of every module (read from its source, those
inside functions included, since a lazy import is still an arrow), so the
layout in ``docs/layout.md`` cannot drift.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "bearing_sim_ros"

#: room -> floor; a room imports only rooms on lower floors (and itself).
ROOMS = {"dsp": 0, "physics": 0, "io": 1, "rig": 2, "datasets": 3, "diagnosis": 4,
         "ros": 5, "cli": 5}

MAX_LINES = 500
#: Modules that must stay whole, with the reason.
WHOLE = {
    "physics/kernel.py": "the stepping loop and the helpers it inlines are one compilation "
                         "unit: lazy_njit turns a module's deferred functions into dispatchers "
                         "together, and the ahead-of-time twin is built from the module and "
                         "named by its source's hash, so a split would cross both and put the "
                         "kernel's bit-identity across twin and JIT at risk",
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports(name: str) -> set[str]:
    """The package's modules that ``name`` imports, anywhere in its source."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            candidates = [target] + [f"{target}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            candidates = [a.name for a in node.names]
        else:
            continue
        found |= {c for c in candidates if c in MODULES and c != name}
    return found


GRAPH = {name: imports(name) for name in MODULES}


def room(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None          # None: the package's face


def test_the_top_holds_only_the_face_and_the_rooms():
    top = sorted(p.name for p in PACKAGE.iterdir()
                 if p.name != "__pycache__" and not p.name.endswith(".egg-info"))
    assert top == sorted(["__init__.py", *ROOMS]), top
    for name in ROOMS:
        init = PACKAGE / name / "__init__.py"
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc and f"Room ``{name}``" in doc and "May import" in doc, name


def test_no_module_is_over_500_lines_but_those_that_must_stay_whole():
    long = {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines())
            for p in MODULES.values()}
    over = {k: n for k, n in long.items() if n > MAX_LINES and k not in WHOLE}
    assert not over, over
    for k in WHOLE:                                       # an exemption that is still needed
        assert long[k] > MAX_LINES, k


def test_no_room_imports_a_higher_one():
    upward = []
    for name, targets in GRAPH.items():
        here = room(name)
        for target in targets:
            there = room(target)
            if there is None:
                continue                # the face: __version__, which imports nothing eager
            if here is None:
                upward.append((name, target))     # the face itself imports no room eagerly
            elif there != here and ROOMS[there] >= ROOMS[here]:
                upward.append((name, target))
    assert not upward, upward


def test_the_face_imports_nothing_eagerly():
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    top_level = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    assert all(not isinstance(n, ast.ImportFrom) or n.module in ("__future__",)
               for n in top_level if isinstance(n, ast.ImportFrom)), top_level
    assert GRAPH["bearing_sim_ros"] == set()


def test_there_is_no_import_circle():
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):                                          # Tarjan's strongly connected parts
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(GRAPH[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                circles.append(sorted(part))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_graph_sees_a_lazy_import():
    """The checks above would pass vacuously if the parser missed imports in functions."""
    assert "bearing_sim_ros.io.scene" in GRAPH["bearing_sim_ros.io.messages"]   # inside __init__
    assert "bearing_sim_ros.io.messages" in GRAPH["bearing_sim_ros.rig.frontend"]


@pytest.mark.parametrize("name", ["load_config", "Session", "Rig", "Scenario", "load_scenario",
                                  "characteristic_frequencies", "run_design", "load_design",
                                  "EnvelopeDetector", "run_benchmark"])
def test_the_face_gives_the_names_a_user_needs(name):
    import bearing_sim_ros

    assert name in bearing_sim_ros.__all__
    assert getattr(bearing_sim_ros, name).__name__ == name


def test_the_old_module_paths_still_import_with_a_warning():
    import importlib
    import sys
    import warnings

    import bearing_sim_ros

    for old, new in bearing_sim_ros.MOVED.items():
        sys.modules.pop(f"bearing_sim_ros.{old}", None)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            module = importlib.import_module(f"bearing_sim_ros.{old}")
        assert module is importlib.import_module(f"bearing_sim_ros.{new}"), old
        assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message)
                   for w in caught), old
    with pytest.warns(DeprecationWarning, match="rig.frontend"):
        from bearing_sim_ros.rig import Rig
    assert Rig is bearing_sim_ros.Rig


def test_an_old_path_leaves_the_module_it_names_intact():
    """importlib gives the old path's spec to the module it loads; the finder puts the
    module's own spec back, so a moved package stays a package (its data files load)."""
    import importlib
    import sys
    import warnings
    from importlib import resources

    new = importlib.import_module("bearing_sim_ros.diagnosis.diagnosability")
    sys.modules.pop("bearing_sim_ros.diagnosability", None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        importlib.import_module("bearing_sim_ros.diagnosability")
    assert new.__spec__.name == "bearing_sim_ros.diagnosis.diagnosability"
    assert new.__spec__.submodule_search_locations
    assert resources.files(new.__name__).joinpath("published.yaml").read_text()
