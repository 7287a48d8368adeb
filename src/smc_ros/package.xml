<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>smc_ros</name>
  <version>0.1.0</version>
  <description>Node plumbing shared by the suite's rclpy nodes: parameter binding with descriptors, QoS profiles and wire subscriptions, the controller node base class (watchdog, time base, ~/state), process start and exit.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>smc_core</exec_depend>
  <exec_depend>mm_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
