<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lta_core</name>
  <version>0.1.0</version>
  <description>LTA's ground floor: robot constants, state records, rotations, the tick-protocol and input cores, the backend interface and topic names (pure), and in lta_core.ros the ROS edge all nodes share.</description>
  <maintainer email="lta@example.org">LTA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <!-- lta_core.ros only -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lta_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
