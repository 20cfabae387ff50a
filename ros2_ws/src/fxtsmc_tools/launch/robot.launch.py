"""Any scenario's robot, or any URDF's, with a gains file: the three nodes, a process each, as
`fxtsmc bringup --separate` starts them (without its recording and report).

    ros2 launch fxtsmc_tools robot.launch.py scenario:=iiwa7 [params_file:=my_gains.yaml] \
        [mode:=lockstep|free] [control_rate_hz:=1000.0] [physics_rate_hz:=10000.0] [min_subscribers:=2]
    ros2 launch fxtsmc_tools robot.launch.py urdf:=/path/panda.urdf params_file:=gains.yaml [...]

With `urdf` the plant and trajectory nodes load that robot (its scenario by scenario_from_urdf's
rule; their `scenario` reads the robot's name) and `params_file` is required: the controller's
gains for its joints (`fxtsmc design --urdf FILE --out gains.yaml` writes one).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def robot_nodes(context):
    """The three nodes, their parameters from the launch arguments (the plant's
    real_time_factor only in free mode, the one mode it acts in)."""
    from fxtsmc_tools.bringup import params_file_for

    def argument(name):
        return LaunchConfiguration(name).perform(context)

    scenario, mode, urdf = argument("scenario"), argument("mode"), argument("urdf")
    if urdf and not argument("params_file"):
        raise RuntimeError("robot.launch.py: urdf:=FILE needs params_file:=gains.yaml, the controller's gains for "
                           "its joints (fxtsmc design --urdf FILE --out gains.yaml writes one)")
    gains_file = argument("params_file") or str(params_file_for(scenario))
    control_rate_hz, physics_rate_hz = float(argument("control_rate_hz")), float(argument("physics_rate_hz"))
    free = {"real_time_factor": float(argument("real_time_factor"))} if mode == "free" else {}
    robot = {"urdf": urdf} if urdf else {"scenario": scenario}  # with a URDF, scenario reads the robot's name
    return [
        Node(package="fxtsmc_sim", executable="trajectory", name="fxtsmc_trajectory", output="screen",
             parameters=[robot, {"time_grid_hz": physics_rate_hz, "control_rate_hz": control_rate_hz}]),
        Node(package="fxtsmc_controller", executable="controller", name="fxtsmc_controller", output="screen",
             parameters=[gains_file, {"law": argument("law"), "switching": argument("switching"),
                                      "control_period_s": 1.0 / control_rate_hz}]),
        Node(package="fxtsmc_sim", executable="plant", name="fxtsmc_plant", output="screen",
             parameters=[robot, {"mode": mode, "physics_rate_hz": physics_rate_hz, "control_rate_hz": control_rate_hz,
                                 "min_subscribers": int(argument("min_subscribers")), **free}]),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="paper68", description="fxtsmc_sim.scenarios"),
        DeclareLaunchArgument("urdf", default_value="",
                              description="any fixed-base URDF file instead of the scenario's robot "
                                          "(needs params_file)"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="the controller's parameters; empty: the scenario robot's gains file"),
        DeclareLaunchArgument("mode", default_value="lockstep", choices=["lockstep", "free"]),
        DeclareLaunchArgument("control_rate_hz", default_value="1000.0"),
        DeclareLaunchArgument("physics_rate_hz", default_value="10000.0",
                              description="a whole multiple of control_rate_hz"),
        DeclareLaunchArgument("law", default_value="fxtsmc"),
        DeclareLaunchArgument("switching", default_value="explicit"),
        DeclareLaunchArgument("real_time_factor", default_value="1.0", description="free mode only"),
        DeclareLaunchArgument("min_subscribers", default_value="1",
                              description="2 with a recorder of /joint_states running: the plant waits for it"),
        OpaqueFunction(function=robot_nodes),
    ])
