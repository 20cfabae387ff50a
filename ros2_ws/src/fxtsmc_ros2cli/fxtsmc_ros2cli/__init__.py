"""`ros2`-compatible command-line verbs for machines where ROS 2 comes only from wheels.

The verbs keep ros2cli's syntax, output and exit codes, and talk to nodes only through the
standard graph API and the rcl_interfaces parameter services, so they and the real `ros2` CLI are
interchangeable. Installed as `fxtsmc-ros2`; `python -m fxtsmc_ros2cli` works too.
"""
