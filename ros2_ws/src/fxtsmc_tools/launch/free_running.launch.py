"""Interactive use: the plant free-running (physics paced by the wall clock at
`real_time_factor`, the newest command held) at 10 kHz, control at 1 kHz, no horizon: it runs
until Ctrl-C. Gains and law can be changed live (`ros2 param set /fxtsmc_controller ...`).

    ros2 launch fxtsmc_tools free_running.launch.py [real_time_factor:=0.5] [switching:=implicit]
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

CONTROL_RATE_HZ = 1000.0
PHYSICS_RATE_HZ = 10000.0


def generate_launch_description():
    gains_file = PathJoinSubstitution([FindPackageShare("fxtsmc_robots"), "config", "paper.yaml"])
    return LaunchDescription([
        DeclareLaunchArgument("real_time_factor", default_value="0.5",
                              description="sim seconds per wall second the plant keeps (changeable live)"),
        # implicit keeps up with real time in our measurements (README, Benchmark)
        DeclareLaunchArgument("switching", default_value="implicit",
                              choices=["explicit", "boundary_layer", "implicit"],
                              description="how the controller samples the switching term"),
        Node(package="fxtsmc_sim", executable="trajectory", name="fxtsmc_trajectory", output="screen",
             parameters=[{"scenario": "paper68", "time_grid_hz": PHYSICS_RATE_HZ,
                          "control_rate_hz": CONTROL_RATE_HZ}]),
        Node(package="fxtsmc_controller", executable="controller", name="fxtsmc_controller", output="screen",
             parameters=[gains_file, {"law": "fxtsmc", "switching": LaunchConfiguration("switching"),
                                      "control_period_s": 1.0 / CONTROL_RATE_HZ}]),
        Node(package="fxtsmc_sim", executable="plant", name="fxtsmc_plant", output="screen",
             parameters=[{"scenario": "paper68", "mode": "free", "physics_rate_hz": PHYSICS_RATE_HZ,
                          "control_rate_hz": CONTROL_RATE_HZ,
                          "real_time_factor": LaunchConfiguration("real_time_factor")}]),
    ])
