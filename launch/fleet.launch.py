"""Start a fleet of rigs, each in its own namespace with its own seed and faults.

    ros2 launch bearing_sim_ros fleet.launch.py count:=4
    ros2 launch bearing_sim_ros fleet.launch.py faults:=/path/to/fleet.yaml record_dir:=/data/bags
    ros2 launch bearing_sim_ros fleet.launch.py count:=8 lifecycle:=true

``faults`` is a YAML list of rigs (see bearing_sim_ros.ros.fleet and
config/fleets/cwru.yaml). Each rig is one process. At 48 kHz a rig whose every
topic has a reader takes about 20 % of one core, and one core kept 12 rigs in
real time when only one topic of each was read (docs: ROS integration, performance).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from bearing_sim_ros.ros.fleet import fleet


def _rigs(context, *args, **kwargs):
    value = {name: LaunchConfiguration(name).perform(context)
             for name in ("config", "count", "faults", "seed", "record_dir", "lifecycle",
                          "real_time_factor")}
    lifecycle = value["lifecycle"].lower() in ("true", "1", "yes")
    nodes = []
    for rig in fleet(value["config"], count=int(value["count"] or 0),
                     faults=value["faults"] or None, seed=int(value["seed"]),
                     record_dir=value["record_dir"],
                     share_dir=FindPackageShare("bearing_sim_ros").perform(context)):
        nodes.append(Node(
            package="bearing_sim_ros",
            executable="bearing_sim_lifecycle_node" if lifecycle else "bearing_sim_node",
            name="bearing_sim",
            namespace=rig.namespace,
            parameters=[value["config"], {
                **rig.parameters(),
                "real_time_factor": float(value["real_time_factor"]),
            }],
            output="screen",
            emulate_tty=True,
        ))
    return nodes


def generate_launch_description():
    default_config = PathJoinSubstitution(
        [FindPackageShare("bearing_sim_ros"), "config", "paper_jis6306.yaml"])
    args = [
        DeclareLaunchArgument("config", default_value=default_config,
                              description="base rig parameters (ROS params YAML)"),
        DeclareLaunchArgument("count", default_value="0",
                              description="number of rigs (0: one per entry of faults)"),
        DeclareLaunchArgument("faults", default_value="",
                              description="YAML list of rigs: name, set, seed, record"),
        DeclareLaunchArgument("seed", default_value="1",
                              description="sensor.seed of the first rig; rig i gets seed + i"),
        DeclareLaunchArgument("record_dir", default_value="",
                              description="record each rig to <record_dir>/<name>"),
        DeclareLaunchArgument("lifecycle", default_value="false",
                              description="start managed nodes (bearing_sim_lifecycle_node)"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulated seconds per wall second, every rig"),
    ]
    return LaunchDescription(args + [OpaqueFunction(function=_rigs)])
