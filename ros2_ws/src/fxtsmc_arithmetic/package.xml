<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fxtsmc_arithmetic</name>
  <version>0.2.0</version>
  <description>The same numbers on every machine: numpy's and libm's kernels pinned for every process of the suite, and the small (n &lt;= 7) products and solves of the experiments kept off BLAS.</description>
  <maintainer email="fxtsmc@example.org">fxtsmc developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>python3-numpy</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
