"""ROS 2 (Jazzy) launch file for the suite: the four nodes with one parameter file.

    ros2 launch launch_scripts/suite.launch.py config:=config/planar3r.yaml

With the workspace built by colcon the executables are found by package name; without it,
set bin_dir:=/path/to/target/release to start the cargo-built binaries directly.
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch.actions import ExecuteProcess

NODES = ["joint_servo", "kinematic_controller", "trajectory_generator", "manipulability_monitor"]


def _nodes(context):
    config = os.path.abspath(LaunchConfiguration("config").perform(context))
    bin_dir = LaunchConfiguration("bin_dir").perform(context)
    if bin_dir:
        return [ExecuteProcess(cmd=[os.path.join(bin_dir, n), "--ros-args", "--params-file", config], name=n, output="screen")
                for n in NODES]
    return [Node(package=n, executable=n, name=n, parameters=[config], output="screen") for n in NODES]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value="config/planar3r.yaml", description="parameter file"),
        DeclareLaunchArgument("bin_dir", default_value="", description="directory of cargo-built binaries (optional)"),
        OpaqueFunction(function=_nodes),
    ])
