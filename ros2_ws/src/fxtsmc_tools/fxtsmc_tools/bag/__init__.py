"""`ros2 bag` for wheel-only ROS 2 installs: record, play, info, reindex in rosbag2's MCAP layout."""
