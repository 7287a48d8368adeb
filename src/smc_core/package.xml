<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>smc_core</name>
  <version>0.1.0</version>
  <description>The rclpy-free single definitions of the mobile-manipulator SMC suite: sliding-mode primitives (sat, sig, angle wrap), metrics, parameter specifications, step clock and watchdog, the control-law base class.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
