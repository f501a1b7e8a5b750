<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_analysis</name>
  <version>0.1.0</version>
  <description>Analysis of NFTSMC runs: recorded rosbag2 bags joined by stamp into traces, metrics, the paper's figures, runs compared side by side and the comparison of control laws.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_core</exec_depend>
  <exec_depend>nftsmc_ros</exec_depend>
  <exec_depend>nftsmc_recorder</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags: rosdistro's key is a pip key; its pinned version is in
       requirements-jazzy.txt (requirements.txt on the pip path). -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
