"""A small node for the ros2cli tests: a few parameters of each kind, /demo at 50 Hz (a count),
and three topics whose every message is the same, for `ros2 topic echo`: /demo_state (a
sensor_msgs/JointState with a stamp, names, float64 sequences, one of them empty),
/demo_array (a std_msgs/Float64MultiArray: a sequence of nested messages and one of floats)
and /demo_pose (a geometry_msgs/PoseWithCovariance: a fixed-size float64[36] array); and
/demo_mixed, a std_msgs/String from two publishers, one reliable and one best effort.

    python tests/ros2cli_demo_node.py
"""

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from geometry_msgs.msg import PoseWithCovariance
from rclpy.node import Node
from sensor_msgs.msg import JointState
from rclpy.qos import qos_profile_sensor_data
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension, String

from fxtsmc_node.dds_transport import init_rclpy

PUBLISH_RATE_HZ = 50.0
FIXED_RATE_HZ = 10.0  # /demo_state and /demo_array


class DemoNode(Node):
    def __init__(self):
        super().__init__("demo_node")
        self.declare_parameter("gains", [300.0, 100.0, 35.0], ParameterDescriptor(
            description="demo gains", floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)]))
        self.declare_parameter("count", 3)
        self.declare_parameter("robot_name", "arm3", ParameterDescriptor(read_only=True))
        self.declare_parameter("enabled", True)
        self.declare_parameter("joints", ["j1", "j2", "j3"])
        self.declare_parameter("limits", [10, 20])
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.publisher = self.create_publisher(Float64, "/demo", 10)
        self.timer = self.create_timer(1.0 / PUBLISH_RATE_HZ, self.on_timer)
        self.sent = 0
        state = JointState(name=["j1", "j2", "j3"], position=[0.5, -1.0, 0.25], effort=[1.5, 0.0, -2.0])
        state.header.stamp.sec, state.header.stamp.nanosec, state.header.frame_id = 12, 500000000, "base"
        array = Float64MultiArray(data=[1.0, 2.5, -3.0])
        array.layout.dim = [MultiArrayDimension(label="joints", size=3, stride=3)]
        pose = PoseWithCovariance(covariance=[0.5 * i for i in range(36)])
        pose.pose.position.x, pose.pose.orientation.w = 1.25, 1.0
        fixed = [(self.create_publisher(JointState, "/demo_state", 10), state),
                 (self.create_publisher(Float64MultiArray, "/demo_array", 10), array),
                 (self.create_publisher(PoseWithCovariance, "/demo_pose", 10), pose),
                 (self.create_publisher(String, "/demo_mixed", 10), String(data="reliable")),
                 (self.create_publisher(String, "/demo_mixed", qos_profile_sensor_data), String(data="best effort"))]
        self.fixed_timer = self.create_timer(1.0 / FIXED_RATE_HZ, lambda: [pub.publish(msg) for pub, msg in fixed])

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
