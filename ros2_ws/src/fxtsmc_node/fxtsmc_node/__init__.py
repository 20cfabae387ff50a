"""The node runtime of the suite's nodes: executor, main, parameter tables, the DDS profile, the reset epoch."""
