"""Interactive use: the plant free-running (physics paced by the wall clock at
`real_time_factor`, 0.5 unless given; the newest command held) at 10 kHz, control at 1 kHz, no
horizon: it runs until Ctrl-C. The law and switching are config/paper.yaml's unless given;
implicit switching keeps up with real time in our measurements (README, Benchmark). Gains and
law can be changed live (`ros2 param set /fxtsmc_controller ...`).

    ros2 launch fxtsmc_tools free_running.launch.py [real_time_factor:=0.5] [switching:=implicit] [view_port:=8080]
"""

from fxtsmc_bringup.launch_nodes import launch_description


def generate_launch_description():
    return launch_description("free_running.launch.py", arguments=("real_time_factor", "law", "switching", "view_port"),
                              preset={"scenario": "paper68", "mode": "free", "real_time_factor": "0.5"})
