"""The paper's scenario (68) as `make demo` runs it, a process per node: lockstep, control at
1 kHz, physics at 10 kHz, the paper's gains. The plant stops at the scenario's horizon (10 s of
sim time); nothing is recorded: `fxtsmc bringup` records and reports, or start
`ros2 bag record ... /joint_states ...` first and launch with min_subscribers:=2, so that the
plant waits for the recorder too and the bag holds state 0 on.

    ros2 launch fxtsmc_tools paper68_lockstep.launch.py [min_subscribers:=2]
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
        DeclareLaunchArgument("min_subscribers", default_value="1",
                              description="subscriptions of /joint_states the plant waits for: the controller, "
                                          "and a recorder if any"),
        Node(package="fxtsmc_sim", executable="trajectory", name="fxtsmc_trajectory", output="screen",
             parameters=[{"scenario": "paper68", "time_grid_hz": PHYSICS_RATE_HZ,
                          "control_rate_hz": CONTROL_RATE_HZ}]),
        Node(package="fxtsmc_controller", executable="controller", name="fxtsmc_controller", output="screen",
             parameters=[gains_file, {"law": "fxtsmc", "switching": "explicit",
                                      "control_period_s": 1.0 / CONTROL_RATE_HZ}]),
        # last, as bring-up starts it: state 0 goes out once min_subscribers have matched /joint_states
        Node(package="fxtsmc_sim", executable="plant", name="fxtsmc_plant", output="screen",
             parameters=[{"scenario": "paper68", "mode": "lockstep", "physics_rate_hz": PHYSICS_RATE_HZ,
                          "control_rate_hz": CONTROL_RATE_HZ,
                          "min_subscribers": LaunchConfiguration("min_subscribers")}]),
    ])
