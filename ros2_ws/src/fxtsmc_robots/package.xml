<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_robots</name>
  <version>0.2.0</version>
  <description>Every fact about the suite's robots: URDFs, joints, limits, damping, the analytic arm3 model, bounds sampled from any URDF, inertia bounds and the default controller parameters files.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>fxtsmc_arithmetic</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-pybullet</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
