<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_studies</name>
  <version>0.2.0</version>
  <description>The in-process experiments, no rclpy: the closed loop and its tape, the continuous-time run, compare, delay, sensing, sweep, design check, theory audit, fingerprint, tables and figures.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_controller</exec_depend>
  <exec_depend>fxtsmc_msgs_py</exec_depend>
  <exec_depend>fxtsmc_robots</exec_depend>
  <exec_depend>fxtsmc_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
