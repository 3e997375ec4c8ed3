<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lta_policies</name>
  <version>0.1.0</version>
  <description>Locomotion and gait-selection policies: networks, observations, metrics, vectorised training env, PPO training, pi_L and pi_G nodes.</description>
  <maintainer email="lta@example.org">LTA developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lta_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>lta_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>lta_sim</exec_depend>
  <exec_depend>lta_estimator</exec_depend>
  <exec_depend>lta_bgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-torch</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
