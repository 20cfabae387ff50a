"""`ros2 bag` for wheel-only ROS 2 installs: record, play, info, reindex in rosbag2's MCAP layout."""

COMMAND_HELP = "Various rosbag related sub-commands"  # listed by `ros2 -h` without importing the verbs
