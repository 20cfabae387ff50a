"""`ros2 launch fxtsmc_tools paper68_lockstep.launch.py`, kept for one release (CHANGELOG.md, 0.2.0): the launch
file is `ros2 launch fxtsmc_bringup paper68_lockstep.launch.py`, which this includes with the arguments given."""

from launch import LaunchDescription
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import PathJoinSubstitution
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    return LaunchDescription([IncludeLaunchDescription(PythonLaunchDescriptionSource(
        PathJoinSubstitution([FindPackageShare("fxtsmc_bringup"), "launch", "paper68_lockstep.launch.py"])))])
