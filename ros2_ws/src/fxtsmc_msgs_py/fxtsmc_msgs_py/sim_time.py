"""Sim time as the graph carries it: integer nanoseconds (the stamps' unit). Pure: the in-process
loop uses it without loading rclpy; fxtsmc_msgs_py.interface builds the stamps on it."""


def time_to_ns(t_s: float) -> int:
    """Sim time in s -> integer nanoseconds (nearest)."""
    return int(round(t_s * 1e9))
