"""A small node for the ros2cli tests: a few parameters of each kind and /demo at 50 Hz.

    python tests/ros2cli_demo_node.py
"""

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from std_msgs.msg import Float64

from fxtsmc_msgs_py.dds_transport import init_rclpy

PUBLISH_RATE_HZ = 50.0


class DemoNode(Node):
    def __init__(self):
        super().__init__("demo_node")
        self.declare_parameter("gains", [300.0, 100.0, 35.0], ParameterDescriptor(
            description="demo gains", floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]))
        self.declare_parameter("count", 3)
        self.declare_parameter("robot_name", "arm3", ParameterDescriptor(read_only=True))
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.publisher = self.create_publisher(Float64, "/demo", 10)
        self.timer = self.create_timer(1.0 / PUBLISH_RATE_HZ, self.on_timer)
        self.sent = 0

    def on_set_parameters(self, parameters):
        for parameter in parameters:
            value = parameter.value
            values = [value] if isinstance(value, (bool, int, float, str)) else list(value or [])
            if any(isinstance(v, (int, float)) and not isinstance(v, bool) and v < 0 for v in values):
                return SetParametersResult(successful=False, reason=f"{parameter.name} must be non-negative")
        return SetParametersResult(successful=True)

    def on_timer(self):
        self.sent += 1
        self.publisher.publish(Float64(data=0.5 * self.sent))


def main():
    init_rclpy()  # loopback-only, as the suite's nodes
    node = DemoNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
