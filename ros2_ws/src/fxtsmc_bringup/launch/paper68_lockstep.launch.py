"""The paper's scenario (68) as `make demo` runs it, a process per node: lockstep, control at
1 kHz, physics at 10 kHz, the paper's gains (config/paper.yaml, its law and switching unless
law:= or switching:= is given). The plant stops at the scenario's horizon (10 s of sim time);
nothing is recorded: `fxtsmc bringup` records and reports, or start
`ros2 bag record ... /joint_states ...` first and launch with min_subscribers:=2, so that the
plant waits for the recorder too and the bag holds state 0 on.

    ros2 launch fxtsmc_tools paper68_lockstep.launch.py [min_subscribers:=2] [switching:=implicit]
"""

from fxtsmc_bringup.launch_nodes import launch_description


def generate_launch_description():
    return launch_description("paper68_lockstep.launch.py", arguments=("law", "switching", "min_subscribers"),
                              preset={"scenario": "paper68", "mode": "lockstep"})
