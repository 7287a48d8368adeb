<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mm_analysis</name>
  <version>0.1.0</version>
  <description>Analysis of runs: the tracking report of a bag (metrics, per-axis plots) and the Monte Carlo robustness study of the laws.</description>
  <maintainer email="maintainers@mm-smc.dev">mm-smc maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mm_sim_bridge</exec_depend>
  <exec_depend>smc_core</exec_depend>
  <exec_depend>mm_tools</exec_depend>
  <exec_depend>mm_description</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>smc_arm_controller</exec_depend>
  <exec_depend>smc_platform_controller</exec_depend>
  <exec_depend>mm_bag</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
