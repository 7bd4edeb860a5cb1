"""ROS packaging: what colcon, ros2 run and ros2 launch rely on."""

import ast
import configparser
import re
import xml.etree.ElementTree as ET

from conftest import ROOT


def console_scripts():
    text = (ROOT / "setup.py").read_text()
    return dict(re.findall(r'"([\w-]+) = (bearing_sim_ros[\w.]+:\w+)"', text))


def test_package_xml_format_3_with_runtime_deps():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "bearing_sim_ros"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "std_msgs", "sensor_msgs", "diagnostic_msgs", "rosgraph_msgs",
            "python3-numpy", "python3-scipy"} <= deps
    assert root.find("export/build_type").text == "ament_python"


def test_scripts_install_where_ros2_run_looks():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    assert cfg["install"]["install_scripts"] == "$base/lib/bearing_sim_ros"
    assert cfg["develop"]["script_dir"] == "$base/lib/bearing_sim_ros"
    assert (ROOT / "resource" / "bearing_sim_ros").exists()


def test_entry_points_exist():
    import importlib
    scripts = console_scripts()
    assert {"bearing-sim", "bearing_sim_node", "bearing_sim_lifecycle_node"} <= set(scripts)
    for target in scripts.values():
        module, func = target.split(":")
        assert callable(getattr(importlib.import_module(module), func)), target


def test_launch_file_starts_the_declared_executable():
    tree = ast.parse((ROOT / "launch" / "bearing_sim.launch.py").read_text())
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in funcs
    kw = {k.arg: k.value.value for n in ast.walk(tree) if isinstance(n, ast.Call)
          for k in n.keywords if isinstance(k.value, ast.Constant)}
    assert kw["executable"] in console_scripts() and kw["package"] == "bearing_sim_ros"
    assert kw["name"] == "bearing_sim"
