"""Every topic and the service of the LTA stack, by name, and the QoS each needs: one place.

Control topics are reliable and volatile (a lost tick would stall lockstep; DESIGN 4); the latched
ones are reliable and transient-local, keeping their last ``LATCHED_DEPTH`` messages for a node
that starts late. ``lta_core.ros.node_runtime.qos_for`` builds the rclpy profile of a name. Pure.
"""

from __future__ import annotations

# --- the simulator (or a robot) ---
SENSOR_STATE = "/lta/sensor_state"         # lta_msgs/SensorState: sigma, one per control tick
IMU = "/lta/imu"                           # sensor_msgs/Imu (tools)
JOINT_STATES = "/lta/joint_states"         # sensor_msgs/JointState (tools)
GROUND_TRUTH = "/lta/sim/ground_truth"     # lta_msgs/SimGroundTruth, simulation only
CLOCK = "/clock"                           # rosgraph_msgs/Clock: sim time, the tick offer in lockstep
SIM_RESET = "/lta/sim/reset"               # std_srvs/Trigger service: a new episode
# --- the controller chain ---
ROBOT_STATE = "/lta/robot_state"           # lta_msgs/RobotState: s, from the estimator
CMD_VEL = "/cmd_vel"                       # geometry_msgs/Twist: enters once, at the gait selector
GAIT_OVERRIDE = "/lta/gait_override"       # lta_msgs/GaitCommand from a user (AUTO releases)
GAIT_COMMAND = "/lta/gait_command"         # lta_msgs/GaitCommand: Γ and v_cmd, selector -> scheduler
GAIT_REFERENCE = "/lta/gait_reference"     # lta_msgs/GaitReference: β_L, β_G and the v_cmd taken
JOINT_COMMAND = "/lta/joint_command"       # lta_msgs/JointCommand: q*, Kp, Kd from π_L
# --- command scripts and recording ---
SCRIPT_COMMAND = "/lta/script_command"     # lta_msgs/ScriptCommand: a script's ticks, sent ahead
COMMAND_MODE = "/lta/command_mode"         # std_msgs/String: "script" or "teleop"
RECORDER_PROGRESS = "/lta/recorder/progress"   # rosgraph_msgs/Clock: the newest tick recorded
# --- written into a copy of a recording by `bag viz`, never live ---
ROBOT_DESCRIPTION = "/robot_description"
TF = "/tf"
TF_STATIC = "/tf_static"
VIZ_MARKERS = "/lta/viz/markers"

# Latched topics, and how many messages each keeps: a script's every tick, deeper than its
# lookahead; the latest mode and recorder progress.
LATCHED_DEPTH = {SCRIPT_COMMAND: 200, COMMAND_MODE: 1, RECORDER_PROGRESS: 1}
