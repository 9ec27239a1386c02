"""The squeal monitors of the four wheels of a bogie, each in its own namespace.

    ros2 launch squeal_ros bogie.launch.py [params_file:=...] [bogie:=bogie1]

Wheel <bogie>/axle1_left reads its inputs from /<bogie>/axle1_left/angle_of_attack etc.
(the relative topic names of the parameter file) and reports hardware_id <bogie>/axle1_left.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

WHEELS = ("axle1_left", "axle1_right", "axle2_left", "axle2_right")


def generate_launch_description():
    default_params = os.path.join(
        get_package_share_directory("squeal_ros"), "config", "squeal_monitor.yaml"
    )
    bogie = LaunchConfiguration("bogie")
    params_file = LaunchConfiguration("params_file")
    monitors = [
        Node(
            package="squeal_ros",
            executable="squeal_monitor",
            name="squeal_monitor",
            namespace=[bogie, "/", wheel],
            parameters=[params_file, {"wheel_id": [bogie, "/", wheel]}],
            output="screen",
            emulate_tty=True,
        )
        for wheel in WHEELS
    ]
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "params_file",
                default_value=default_params,
                description="squeal_monitor parameter YAML, shared by the wheels",
            ),
            DeclareLaunchArgument(
                "bogie",
                default_value="bogie",
                description=(
                    "Bogie namespace; wheels are <bogie>/axle1_left ... <bogie>/axle2_right"
                ),
            ),
            *monitors,
        ]
    )
