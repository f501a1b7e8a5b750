<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_dashboard</name>
  <version>0.1.0</version>
  <description>A web dashboard of the live NFTSMC loop (live plots of the loop topics and a control for every parameter of controller, observer and plant, through their standard parameter services), and a Foxglove WebSocket bridge of it for the Foxglove app.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_ros</exec_depend>
  <exec_depend>nftsmc_recorder</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-aiohttp</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- Ubuntu's python3-aiohttp is older than the pinned aiohttp of requirements-jazzy.txt
       (requirements.txt on the pip path), which a sourced Jazzy installs too.  The page's plotting
       library, uPlot, ships in nftsmc_dashboard/static/ (MIT).  The Foxglove bridge's server is
       Foxglove's own SDK, foxglove-sdk, which has no rosdep key: pinned in
       requirements-jazzy.txt. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
