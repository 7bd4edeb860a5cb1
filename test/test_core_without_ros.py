"""The core (physics, simulation, io, analysis, config, cli) imports no ROS."""

import subprocess
import sys

from timing import bound

CODE = r"""
import sys
for name in ("rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs", "rosgraph_msgs",
             "builtin_interfaces"):
    sys.modules[name] = None          # any import of these now fails
import bearing_sim_ros.physics.params, bearing_sim_ros.physics.kinematics
import bearing_sim_ros.physics.defects, bearing_sim_ros.physics.kernel
import bearing_sim_ros.physics.model, bearing_sim_ros.physics.drive
import bearing_sim_ros.physics.sensor, bearing_sim_ros.physics.reference
import bearing_sim_ros.rig.session, bearing_sim_ros.dsp.analysis, bearing_sim_ros.rig.config
import bearing_sim_ros.cli, bearing_sim_ros.io
import pkgutil, importlib, bearing_sim_ros.io as io_pkg
for mod in pkgutil.iter_modules(io_pkg.__path__):
    importlib.import_module(f"bearing_sim_ros.io.{mod.name}")
from bearing_sim_ros.rig.session import Session
from bearing_sim_ros.rig.config import load_config
Session(load_config()).advance(10)
print("ok")
"""


def test_core_imports_and_runs_without_ros():
    res = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         timeout=bound(300))
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "ok"
