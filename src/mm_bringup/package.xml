<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mm_bringup</name>
  <version>0.1.0</version>
  <description>The paper's scenario end to end: the demo supervisor starting the simulator, both controllers and the recorder, then the report; the process helpers it and the tests use.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>smc_ros</exec_depend>
  <exec_depend>smc_core</exec_depend>
  <exec_depend>mm_tools</exec_depend>
  <exec_depend>smc_arm_controller</exec_depend>
  <exec_depend>smc_platform_controller</exec_depend>
  <exec_depend>mm_bag</exec_depend>
  <exec_depend>mm_analysis</exec_depend>
  <exec_depend>mm_description</exec_depend>
  <exec_depend>mm_sim_bridge</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- the live view's Foxglove WebSocket server comes from PyPI (foxglove-sdk, in
       requirements/python.txt): rosdep has no key for it -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
