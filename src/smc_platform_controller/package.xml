<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>smc_platform_controller</name>
  <version>0.1.0</version>
  <description>Kinematic sliding-mode trajectory tracking of the differential-drive platform (Ge et al. 2008, eqs. 1-12) with singularity-free SMC and Kanayama variants.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>smc_ros</exec_depend>
  <exec_depend>smc_core</exec_depend>
  <exec_depend>mm_tools</exec_depend>
  <exec_depend>mm_interfaces</exec_depend>
  <exec_depend>mm_description</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
