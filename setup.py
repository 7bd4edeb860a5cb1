"""ament_python package of the bearing_sim_ros virtual test rig.

On a ROS 2 install, colcon builds it (`colcon build --packages-select
bearing_sim_ros`) and `ros2 run bearing_sim_ros bearing_sim_node` finds the
scripts in lib/bearing_sim_ros. Without ROS, `pip install -e .` gives the same
console scripts on PATH (see the Makefile).
"""

from glob import glob

from setuptools import find_packages, setup

package_name = "bearing_sim_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    package_data={"bearing_sim_ros.diagnosis.diagnosability": ["published.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{package_name}"]),
        (f"share/{package_name}", ["package.xml"]),
        (f"share/{package_name}/config", glob("config/*.yaml")),
        (f"share/{package_name}/config/fleets", glob("config/fleets/*.yaml")),
        (f"share/{package_name}/launch", glob("launch/*.py")),
        (f"share/{package_name}/designs", glob("designs/*.yaml")),
    ],
    # rclpy and the *_msgs packages come from ROS (apt on a ROS install, the
    # requirements-ros.txt wheels here); never list them here, or pip would
    # shadow the system ROS.
    install_requires=["numpy", "scipy", "numba", "PyYAML", "tqdm"],
    extras_require={
        "record": ["mcap", "mcap-ros2-support"],
        "rerun": ["rerun-sdk"],
        "plot": ["matplotlib"],
        "datasets": ["dask[distributed]", "pyarrow"],
        "sim2real": ["scikit-learn", "dask[distributed]", "pyarrow"],
    },
    python_requires=">=3.10",
    zip_safe=True,
    maintainer="bearing_sim_ros maintainers",
    maintainer_email="maintainers@bearing-sim.invalid",
    description="Virtual rolling-bearing test rig for ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bearing-sim = bearing_sim_ros.cli:script",
            "bearing_sim_node = bearing_sim_ros.ros.node:main",
            "bearing_sim_lifecycle_node = bearing_sim_ros.ros.managed:main",
            "bag_replay = bearing_sim_ros.ros.replay:main",
            "envelope_detector = bearing_sim_ros.ros.detector:main",
        ],
    },
)
