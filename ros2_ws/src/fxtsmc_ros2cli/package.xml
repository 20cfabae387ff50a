<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_ros2cli</name>
  <version>0.2.0</version>
  <description>A stand-in for ros2cli for wheel-only ROS 2 installs: ros2 run, param, node, topic and bag verbs with ros2cli's syntax and output.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_arithmetic</exec_depend>
  <exec_depend>fxtsmc_bag</exec_depend>
  <exec_depend>fxtsmc_node</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
