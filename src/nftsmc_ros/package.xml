<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_ros</name>
  <version>0.1.0</version>
  <description>ROS 2 glue shared by the NFTSMC nodes: parameters from the core schema, topic contract, QoS, node main.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
