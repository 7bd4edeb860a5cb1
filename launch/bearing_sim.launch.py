"""Start the virtual rig on a real ROS 2 install.

    ros2 launch bearing_sim_ros bearing_sim.launch.py
    ros2 launch bearing_sim_ros bearing_sim.launch.py namespace:=rig2 \
        config:=/path/to/my_rig.yaml real_time_factor:=0.5 publish_clock:=true
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    default_config = PathJoinSubstitution(
        [FindPackageShare("bearing_sim_ros"), "config", "paper_jis6306.yaml"])
    args = [
        DeclareLaunchArgument("config", default_value=default_config,
                              description="rig parameters (ROS params YAML)"),
        DeclareLaunchArgument("namespace", default_value="",
                              description="namespace that separates rigs, e.g. rig2"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0",
                              description="simulated seconds per wall second; 0 = flat out"),
        DeclareLaunchArgument("publish_clock", default_value="false",
                              description="publish simulation time on /clock"),
    ]
    rig = Node(
        package="bearing_sim_ros",
        executable="bearing_sim_node",
        name="bearing_sim",
        namespace=LaunchConfiguration("namespace"),
        parameters=[LaunchConfiguration("config"), {
            "real_time_factor": LaunchConfiguration("real_time_factor"),
            "publish_clock": LaunchConfiguration("publish_clock"),
        }],
        output="screen",
        emulate_tty=True,
    )
    return LaunchDescription(args + [rig])
