"""The fleet launch file's structure, without launch_ros (not in these wheels)."""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

from bearing_sim_ros.ros.fleet import FleetError, fleet

from conftest import PAPER

ROOT = Path(__file__).resolve().parents[1]
CWRU = ROOT / "config" / "cwru_6205_de_12k.yaml"
FLEET = ROOT / "config" / "fleets" / "cwru.yaml"


class _Recorded:
    """Stands for a launch action or substitution: keeps what it was made with."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _Config(_Recorded):
    values: dict = {}

    def perform(self, context):
        return context[self.args[0]]


class _Share(_Recorded):
    """FindPackageShare: the source tree stands for the installed share directory."""

    def perform(self, context):
        return str(ROOT)


@pytest.fixture
def launch_file(monkeypatch):
    """generate_launch_description of launch/fleet.launch.py, with stand-in launch modules."""
    mods = {
        "launch": {"LaunchDescription": _Recorded},
        "launch.actions": {"DeclareLaunchArgument": _Recorded, "OpaqueFunction": _Recorded},
        "launch.substitutions": {"LaunchConfiguration": _Config,
                                 "PathJoinSubstitution": _Recorded},
        "launch_ros.actions": {"Node": _Recorded},
        "launch_ros.substitutions": {"FindPackageShare": _Share},
    }
    for name, attrs in mods.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attrs))
    monkeypatch.setitem(sys.modules, "launch_ros", types.SimpleNamespace())
    spec = importlib.util.spec_from_file_location("fleet_launch", ROOT / "launch" /
                                                  "fleet.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    def run(**given):
        ld = module.generate_launch_description()
        (declared, opaque) = ld.args[0][:-1], ld.args[0][-1]
        defaults = {a.args[0]: a.kwargs["default_value"] for a in declared}
        context = {**{k: (v if isinstance(v, str) else str(PAPER)) for k, v in
                      defaults.items()}, **{k: str(v) for k, v in given.items()}}
        return defaults, opaque.kwargs["function"](context)
    return run


def test_a_fleet_of_four_has_four_namespaces_and_four_seeds(launch_file):
    defaults, nodes = launch_file(count=4, seed=20)
    assert set(defaults) >= {"config", "count", "faults", "seed", "record_dir", "lifecycle"}
    assert len(nodes) == 4
    assert [n.kwargs["namespace"] for n in nodes] == ["/rig0", "/rig1", "/rig2", "/rig3"]
    params = [n.kwargs["parameters"] for n in nodes]
    assert [p[1]["sensor.seed"] for p in params] == [20, 21, 22, 23]
    assert all(p[0] == str(PAPER) for p in params)
    assert {n.kwargs["name"] for n in nodes} == {"bearing_sim"}
    assert {n.kwargs["executable"] for n in nodes} == {"bearing_sim_node"}
    assert all("record_path" not in p[1] for p in params)


def test_a_faults_file_gives_one_rig_each_with_its_overrides_and_recording(launch_file,
                                                                           tmp_path):
    _, nodes = launch_file(config=CWRU, faults=FLEET, record_dir=tmp_path, lifecycle="true")
    assert [n.kwargs["namespace"] for n in nodes] == ["/healthy", "/inner_007", "/ball_014",
                                                      "/outer_021"]
    assert {n.kwargs["executable"] for n in nodes} == {"bearing_sim_lifecycle_node"}
    p = {n.kwargs["namespace"]: n.kwargs["parameters"][1] for n in nodes}
    assert p["/ball_014"]["fault.type"] == "ball"
    assert p["/ball_014"]["fault.diameter"] == 3.556e-4
    assert p["/outer_021"]["record_path"] == str(tmp_path / "outer_021")
    assert len({q["sensor.seed"] for q in p.values()}) == 4


@pytest.mark.parametrize("kwargs, message", [
    ({"count": 0}, "nothing to launch"),
    ({"count": 5, "faults": FLEET}, "lists only 4 rigs"),
    ({"faults": [{"name": "a", "set": {"fault.tipe": "inner"}}]}, "rig 0 (a): unknown key "
     "'fault.tipe'"),
    ({"faults": [{"name": "a"}, {"name": "a"}]}, "rig 1 (a): the name is used twice"),
    ({"faults": [{"name": "2x"}]}, "name must match"),
    ({"faults": [{"set": {"fault.diameter": -1.0}}]}, "rig 0 (rig0): fault.diameter = -1.0"),
    ({"faults": [{"record": True}]}, "record: true needs record_dir"),
    ({"faults": [{"seed": -3}]}, "seed = -3"),
    ({"faults": [{"colour": "red"}]}, "unknown field"),
])
def test_a_fleet_that_cannot_launch_names_the_rig_and_the_problem(kwargs, message):
    with pytest.raises(FleetError, match=message.replace("(", r"\(").replace(")", r"\)")):
        fleet(PAPER, **kwargs)


def test_every_rig_of_the_shipped_fleet_loads():
    rigs = fleet(CWRU, faults=FLEET)
    assert [r.name for r in rigs] == ["healthy", "inner_007", "ball_014", "outer_021"]


def test_fleet_edges(tmp_path):
    import dataclasses

    rigs = fleet(PAPER, count=2)
    assert [r.seed for r in rigs] == [1, 2]                       # the documented default
    with pytest.raises(dataclasses.FrozenInstanceError):
        rigs[0].seed = 5
    assert len(fleet(CWRU, count=4, faults=FLEET)) == 4          # exactly as many as listed
    assert [r.name for r in fleet(CWRU, count=2, faults=FLEET)] == ["healthy", "inner_007"]
    with pytest.raises(FleetError, match="count = -1: must be >= 0"):
        fleet(PAPER, count=-1)
    assert fleet(PAPER, faults=[{"seed": 0}])[0].seed == 0       # 0 is a seed
    for bad in (True, -1, "3", 1.5):
        with pytest.raises(FleetError, match=r"\(rig0\): seed = .*: must be an integer >= 0"):
            fleet(PAPER, faults=[{"seed": bad}])
    with pytest.raises(FleetError, match="fleet file .*missing.yaml"):
        fleet(PAPER, faults=tmp_path / "missing.yaml")
    broken = tmp_path / "broken.yaml"
    broken.write_text("rigs: [ {name: a\n")
    with pytest.raises(FleetError, match="fleet file .*broken.yaml"):
        fleet(PAPER, faults=broken)
    for text in ("rigs: {a: 1}\n", "rigs: []\n", "- a\n"):
        broken.write_text(text)
        with pytest.raises(FleetError, match="expected a non-empty list under 'rigs'"):
            fleet(PAPER, faults=broken)


def test_a_relative_fleet_file_is_also_looked_up_in_the_share_directory(tmp_path, monkeypatch,
                                                                       launch_file):
    monkeypatch.chdir(tmp_path)                        # a directory without config/fleets
    rigs = fleet(CWRU, faults="config/fleets/cwru.yaml", share_dir=ROOT)
    assert [r.name for r in rigs] == ["healthy", "inner_007", "ball_014", "outer_021"]
    _, nodes = launch_file(config=str(CWRU), faults="config/fleets/cwru.yaml")
    assert [n.kwargs["namespace"] for n in nodes] == ["/healthy", "/inner_007", "/ball_014",
                                                      "/outer_021"]
    with pytest.raises(FleetError) as err:
        fleet(CWRU, faults="config/fleets/nope.yaml", share_dir=ROOT)
    assert str(err.value) == (
        f"fleet file 'config/fleets/nope.yaml' not found (looked at "
        f"{tmp_path / 'config/fleets/nope.yaml'} and {ROOT / 'config/fleets/nope.yaml'})")
    (tmp_path / "mine.yaml").write_text("rigs:\n  - {name: here}\n")
    assert [r.name for r in fleet(CWRU, faults="mine.yaml", share_dir=ROOT)] == ["here"]
