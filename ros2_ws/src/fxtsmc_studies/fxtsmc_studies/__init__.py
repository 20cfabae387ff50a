"""The in-process experiments, no rclpy: the closed loop and its tape, the continuous-time run, compare, delay, sensing, sweep, design check, theory audit, fingerprint, tables and figures."""
