<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_bringup</name>
  <version>0.2.0</version>
  <description>Bring-up of the fxtsmc graph: processes, domains, the start gate, the run and its stop; the three nodes composed in one process; launch files.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_arithmetic</exec_depend>
  <!-- started as a process (python -m fxtsmc_bag record), not imported -->
  <exec_depend>fxtsmc_bag</exec_depend>
  <exec_depend>fxtsmc_controller</exec_depend>
  <exec_depend>fxtsmc_msgs_py</exec_depend>
  <exec_depend>fxtsmc_node</exec_depend>
  <exec_depend>fxtsmc_robots</exec_depend>
  <exec_depend>fxtsmc_ros2cli</exec_depend>
  <exec_depend>fxtsmc_sim</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
