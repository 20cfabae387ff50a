"""`ros2 bag info`: the bag summary in rosbag2_py's layout (format_bag_metadata)."""

from __future__ import annotations

import time

from fxtsmc_bag.storage import Bag

_INDENT = " " * 19  # rosbag2: width of the longest label, "Topic information: "


def file_size_text(size_bytes: int) -> str:
    """rosbag2's size: B without decimals, then KiB/MiB/GiB/TiB with one."""
    size, units = float(size_bytes), ("B", "KiB", "MiB", "GiB", "TiB")
    index = 0
    while size >= 1024 and index < 4:
        size /= 1024
        index += 1
    return f"{size:.0f} B" if index == 0 else f"{size:.1f} {units[index]}"


def seconds_text(nanoseconds: int) -> str:
    """Seconds with milliseconds, e.g. `9.050`.

    rosbag2 prints the milliseconds without leading zeros (9.050 s shows as `9.50`); here they
    are zero-padded so that the number reads right.
    """
    milliseconds = nanoseconds // 1_000_000
    return f"{milliseconds // 1000}.{milliseconds % 1000:03d}"


def time_point_text(nanoseconds: int) -> str:
    """`Dec 14 2026 19:41:41.123 (1797277301.123)`: local time, then seconds since the epoch."""
    local = time.localtime(nanoseconds // 1_000_000_000)
    milliseconds = (nanoseconds // 1_000_000) % 1000
    return (f"{time.strftime('%b %e %Y', local)} {time.strftime('%H:%M:%S', local)}."
            f"{milliseconds:03d} ({seconds_text(nanoseconds)})")


def info_text(bag: Bag) -> str:
    """The text `ros2 bag info` prints (Jazzy layout, services line included)."""
    counts = bag.counts
    topic_lines = [f"Topic: {t.name} | Type: {t.type} | Count: {counts[t.name]} | "
                   f"Serialization Format: {t.serialization_format}" for t in bag.topics]
    files = bag.relative_paths()
    lines = [
        "",
        "Files:             " + ("\n" + _INDENT).join(files),
        "Bag size:          " + file_size_text(bag.size_bytes),
        "Storage id:        mcap",
        "ROS Distro:        " + (bag.ros_distro or "unknown"),
        "Duration:          " + seconds_text(bag.end_ns - bag.start_ns) + "s",
        "Start:             " + time_point_text(bag.start_ns),
        "End:               " + time_point_text(bag.end_ns),
        f"Messages:          {bag.message_count}",
        "Topic information: " + ("\n" + _INDENT).join(topic_lines),
        "Service:           0",
        "Service information: ",
    ]
    return "\n".join(lines) + "\n"
