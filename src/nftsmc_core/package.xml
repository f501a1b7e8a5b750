<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_core</name>
  <version>0.1.0</version>
  <description>ROS-free mathematics of the NFTSMC stack: plants, TSM disturbance observer (Eqs. 13-15), corrected NFTSMC (Eqs. 26-27) and comparison laws, offline simulator.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <!-- Also needs the PyPI package numba for the compiled batch kernel (optional: without
       it a batch runs on numpy), pinned in requirements-jazzy.txt (requirements.txt on
       the pip path). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
