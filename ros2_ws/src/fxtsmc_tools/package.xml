<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_tools</name>
  <version>0.1.0</version>
  <description>fxtsmc command line: simulate, bring-up, report, and ros2-compatible verbs for wheel-only installs.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_controller</exec_depend>
  <exec_depend>fxtsmc_sim</exec_depend>
  <exec_depend>fxtsmc_msgs_py</exec_depend>
  <exec_depend>fxtsmc_robots</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- launch/*.launch.py only, for `ros2 launch` on a full install; nothing else imports them -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
