"""`ros2 run fxtsmc_tools graph` (`python -m fxtsmc_bringup.graph`): the trajectory, controller
and plant nodes composed in one process, as a ROS 2 component container holds nodes (docs/architecture.md).

Still three nodes, with their own names, parameters, services and topics: every `ros2` verb and
every bag looks as with three processes. One executor spins them in one thread and hands their
messages to each other in-process (fxtsmc_node.intra_process; FXTSMC_INTRA_PROCESS=off: over
DDS), so a lockstep step runs plant → controller → plant in one wake; every other reader still
gets each message over DDS.

Parameters: a `--params-file` holds a section per node (`fxtsmc_plant:`, `fxtsmc_trajectory:`,
`fxtsmc_controller:`, or `/**:` for all); a `-p NAME:=VALUE` reaches every node of the process
that declares NAME, as in any process holding several nodes.
"""

from __future__ import annotations

from fxtsmc_controller.controller_node import ControllerNode
from fxtsmc_node.node_main import spin_nodes
from fxtsmc_sim.plant_node import PlantNode
from fxtsmc_sim.trajectory_node import TrajectoryNode

NODES = (TrajectoryNode, ControllerNode, PlantNode)  # in start order: the plant last, as it starts the clock


def main(args=None) -> None:
    spin_nodes(NODES, args)


if __name__ == "__main__":
    main()
