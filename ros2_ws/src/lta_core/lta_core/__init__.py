"""LTA's ground floor: the robot's constants, state records, rotations, the tick-protocol and
input-validation cores, the backend interface and the topic names. Pure: numpy only. Its ROS edge
(message conversions, node runtime, tick node, test helpers) is the subpackage ``lta_core.ros``."""
