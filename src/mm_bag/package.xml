<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mm_bag</name>
  <version>0.1.0</version>
  <description>Recording the suite's topics to rosbag2-compatible MCAP bags, reading them back (damaged files included) and replaying them onto DDS.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mm_tools</exec_depend>
  <exec_depend>smc_ros</exec_depend>
  <exec_depend>mm_description</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
