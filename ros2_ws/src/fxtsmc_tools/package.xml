<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_tools</name>
  <version>0.2.0</version>
  <description>The fxtsmc command: thin subcommands over the studies, the bring-up and the bag report.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_arithmetic</exec_depend>
  <exec_depend>fxtsmc_bag</exec_depend>
  <exec_depend>fxtsmc_bringup</exec_depend>
  <exec_depend>fxtsmc_controller</exec_depend>
  <exec_depend>fxtsmc_sim</exec_depend>
  <exec_depend>fxtsmc_msgs_py</exec_depend>
  <exec_depend>fxtsmc_robots</exec_depend>
  <exec_depend>fxtsmc_studies</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- launch/*.launch.py, kept for one release, include fxtsmc_bringup's -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
