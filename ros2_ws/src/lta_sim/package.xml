<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lta_sim</name>
  <version>0.1.0</version>
  <description>Unitree A1 in MuJoCo: model, terrains, batched backend and the bridge node; the robot constants every package imports.</description>
  <maintainer email="lta@example.org">LTA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lta_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lta_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
