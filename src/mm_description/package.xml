<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mm_description</name>
  <version>0.1.0</version>
  <description>The robots as data: the paper's mobile manipulator as an installed URDF, generated from the controllers' single definitions (Table 1 arm, platform geometry).</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
