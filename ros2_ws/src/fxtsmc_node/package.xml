<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_node</name>
  <version>0.2.0</version>
  <description>The node runtime of the suite's nodes: executor, main, parameter tables, the DDS profile, the reset epoch.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_arithmetic</exec_depend>
  <exec_depend>fxtsmc_msgs_py</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
