# `ros2 param load` in tests/ros2cli_jazzy.py: the node's own section, and `/**` for --use-wildcard.
/**:
  ros__parameters:
    count: 11
demo_node:
  ros__parameters:
    gains: [4.0, 2.0]
    robot_name: arm3
