"""bearing_sim_ros: a virtual rolling-bearing test rig for ROS 2.

The names a user needs are importable from here::

    from bearing_sim_ros import load_config, Session

    session = Session(load_config("config/paper_jis6306.yaml"))
    block = session.advance()

They are loaded on first use, so ``import bearing_sim_ros`` costs nothing. The
package is built in rooms, each importing only those below it (``docs/layout.md``)::

    dsp, physics  ->  io  ->  rig  ->  datasets  ->  diagnosis  ->  ros, cli

Everything outside ``ros`` runs without ROS; only ``bearing_sim_ros.ros`` imports
rclpy. The module paths of 0.1 (``bearing_sim_ros.config``,
``bearing_sim_ros.simulation``, ...) still import, with a DeprecationWarning,
for one more release (they go in 0.2); the changelog says where each went.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings

__version__ = "0.1.0"

#: public name -> the module that defines it
_FACE = {
    "load_config": "rig.config", "loads": "rig.config", "parse_overrides": "rig.config",
    "Config": "rig.config", "ConfigError": "rig.config",
    "Session": "rig.session", "Block": "rig.session", "GroundTruth": "rig.session",
    "IntegratorError": "rig.session", "SpeedCommandError": "rig.session",
    "concatenate": "rig.session",
    "Rig": "rig.frontend",
    "Scenario": "rig.scenario", "ScenarioError": "rig.scenario",
    "load_scenario": "rig.scenario", "loads_scenario": "rig.scenario",
    "ParameterError": "physics.params",
    "characteristic_frequencies": "physics.kinematics",
    "frequency_ratios": "physics.kinematics",
    "load_design": "datasets.design", "Design": "datasets.design",
    "DesignError": "datasets.design",
    "run_design": "datasets.engine", "EngineError": "datasets.engine",
    "EnvelopeDetector": "diagnosis.detector", "Verdict": "diagnosis.detector",
    "run_benchmark": "diagnosis.detector_bench", "load_detector": "diagnosis.detector_bench",
}
__all__ = ["__version__", *_FACE]

#: the module paths of 0.1 -> where they went (kept importable, with a warning, until 0.2)
MOVED = {
    "analysis": "dsp.analysis", "plot": "dsp.plot",
    "compiled": "physics.compiled", "aot": "physics.aot", "geometry": "physics.geometry",
    "config": "rig.config", "rig_params": "rig.params", "yaml_text": "rig.yaml_text",
    "scenario": "rig.scenario", "simulation": "rig.session",
    "detector_bench": "diagnosis.detector_bench",
    "diagnosability": "diagnosis.diagnosability",
    "diagnosability.baseline": "diagnosis.diagnosability.baseline",
    "diagnosability.benchmark": "diagnosis.diagnosability.benchmark",
    "diagnosability.methods": "diagnosis.diagnosability.methods",
    "fleet": "ros.fleet",
}


def __getattr__(name):
    if name in _FACE:
        value = getattr(importlib.import_module(f"{__name__}.{_FACE[name]}"), name)
        globals()[name] = value
        return value
    if name in MOVED:                       # ``bearing_sim_ros.config`` as an attribute
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_FACE])


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module path as the module it moved to, with a DeprecationWarning."""

    def __init__(self):
        self._specs = {}

    def find_spec(self, fullname, path=None, target=None):
        prefix = f"{__name__}."
        if fullname.startswith(prefix) and fullname[len(prefix):] in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        new = f"{__name__}.{MOVED[spec.name[len(__name__) + 1:]]}"
        warnings.warn(f"{spec.name} moved to {new}; the old path goes in 0.2",
                      DeprecationWarning, stacklevel=2)
        module = importlib.import_module(new)
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module):
        # importlib sets the alias's spec on the module it was given: put the module's
        # own back, or it would no longer be a package (importlib.resources, submodules).
        module.__spec__ = self._specs.pop(module.__spec__.name, module.__spec__)


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.insert(0, _MovedModules())      # before the path finder, which would
    # find an old submodule through its aliased package and load it a second time
