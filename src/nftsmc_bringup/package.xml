<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_bringup</name>
  <version>0.1.0</version>
  <description>Entry points of the NFTSMC stack: the launch file, the parameter files of Examples 1 and 2, the composed executable and the nftsmc command (run, simulate, analyze, compare, record, param, tune, dashboard).</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_core</exec_depend>
  <exec_depend>nftsmc_ros</exec_depend>
  <exec_depend>nftsmc_plant</exec_depend>
  <exec_depend>nftsmc_observer</exec_depend>
  <exec_depend>nftsmc_controller</exec_depend>
  <exec_depend>nftsmc_recorder</exec_depend>
  <exec_depend>nftsmc_analysis</exec_depend>
  <exec_depend>nftsmc_tuning</exec_depend>
  <exec_depend>nftsmc_dashboard</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
