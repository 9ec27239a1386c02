"""One wheel's squeal monitor.

ros2 launch squeal_ros squeal_monitor.launch.py [params_file:=...] [namespace:=axle1_left]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    default_params = os.path.join(
        get_package_share_directory("squeal_ros"), "config", "squeal_monitor.yaml"
    )
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file",
                default_value=default_params,
                description="squeal_monitor parameter YAML",
            ),
            DeclareLaunchArgument(
                "namespace", default_value="", description="Namespace of the node and its topics"
            ),
            Node(
                package="squeal_ros",
                executable="squeal_monitor",
                name="squeal_monitor",
                namespace=LaunchConfiguration("namespace"),
                parameters=[LaunchConfiguration("params_file")],
                output="screen",
                emulate_tty=True,
            ),
        ]
    )
