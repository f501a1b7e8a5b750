<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_recorder</name>
  <version>0.1.0</version>
  <description>Records the NFTSMC loop's topics to a rosbag2 bag (MCAP storage, Jazzy metadata), crash-safe, and rebuilds the bag of a killed recorder.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <!-- rosbags: rosdistro's key is a pip key.  Also needs the PyPI package mcap (no
       rosdep key).  Both pinned in requirements-jazzy.txt (requirements.txt on the pip
       path). -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
