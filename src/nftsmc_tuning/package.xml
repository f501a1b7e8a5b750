<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nftsmc_tuning</name>
  <version>0.1.0</version>
  <description>Robust auto-tuning of the NFTSMC controller and TSM observer gains: an Optuna study (CMA-ES, NSGA-II) whose candidates are scored on Monte-Carlo batches of the vectorised simulator over an uncertainty set, evaluated on Dask distributed, with a report.</description>
  <maintainer email="maintainers@nftsmc.invalid">NFTSMC maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>nftsmc_core</exec_depend>
  <exec_depend>nftsmc_analysis</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Also needs the PyPI packages optuna, cmaes, dask and distributed (no rosdep keys),
       pinned in requirements-jazzy.txt (requirements.txt on the pip path). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
