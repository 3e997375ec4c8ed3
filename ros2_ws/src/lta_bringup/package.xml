<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lta_bringup</name>
  <version>0.1.0</version>
  <description>Orchestrator, MCAP recorder, bag tools, teleop, offline analysis and experiment runners of LTA.</description>
  <maintainer email="lta@example.org">LTA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lta_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lta_msgs</exec_depend>
  <exec_depend>lta_sim</exec_depend>
  <exec_depend>lta_estimator</exec_depend>
  <exec_depend>lta_bgs</exec_depend>
  <exec_depend>lta_policies</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
