"""Any scenario's robot, or any URDF's, with a gains file: the three nodes, a process each, as
`fxtsmc bringup --separate` starts them (without its recording and report).

    ros2 launch fxtsmc_tools robot.launch.py scenario:=iiwa7 [params_file:=my_gains.yaml] \
        [mode:=lockstep|free] [control_rate_hz:=1000.0] [physics_rate_hz:=10000.0] [min_subscribers:=2] \
        [law:=fxtsmc] [switching:=implicit] [real_time_factor:=0.5 (with mode:=free)]
    ros2 launch fxtsmc_tools robot.launch.py urdf:=/path/panda.urdf params_file:=gains.yaml [...]

Each argument, when given, is the `fxtsmc bringup` option of the same meaning; omitted, what
bring-up does without it: `law` and `switching` then come from the params file (`ros2 launch
fxtsmc_tools robot.launch.py --show-args` lists them; fxtsmc_bringup.launch_nodes). With `urdf`
the plant and trajectory nodes load that robot (its scenario by scenario_from_urdf's rule; their
`scenario` reads the robot's name) and `params_file` is required: the controller's gains for its
joints (`fxtsmc design --urdf FILE --out gains.yaml` writes one).
"""

from fxtsmc_bringup.launch_nodes import ARGUMENTS, launch_description


def generate_launch_description():
    return launch_description("robot.launch.py", arguments=tuple(ARGUMENTS))
