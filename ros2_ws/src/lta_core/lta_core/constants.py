"""Facts about the Unitree A1 and its control that every LTA package imports.

One place for each fact: leg order, joint order, limits, gains, the nominal pose and the
rates. The geometry and masses are read from the A1 URDF that ships in the pybullet wheel
(``pybullet_data/a1/a1.urdf``); tests check these numbers against that file.
"""

from __future__ import annotations

import numpy as np

# --- orders (REP 103 body frame: x forward, y left, z up) ------------------------------------
LEG_NAMES = ("FL", "FR", "RL", "RR")
JOINTS_PER_LEG = ("hip", "thigh", "calf")
JOINT_NAMES = tuple(f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINTS_PER_LEG)
NUM_LEGS = len(LEG_NAMES)
NUM_JOINTS = len(JOINT_NAMES)

# The URDF names hip/thigh/calf "hip_joint", "upper_joint", "lower_joint"; feet are "*_toe".
URDF_JOINT_SUFFIX = {"hip": "hip_joint", "thigh": "upper_joint", "calf": "lower_joint"}
URDF_JOINT_NAMES = tuple(
    f"{leg}_{URDF_JOINT_SUFFIX[joint]}" for leg in LEG_NAMES for joint in JOINTS_PER_LEG
)
URDF_FOOT_LINKS = tuple(f"{leg}_toe" for leg in LEG_NAMES)
URDF_BASE_LINK = "trunk"

# Sign of y for each leg (left +1, right -1) and of x (front +1, rear -1).
LEG_SIDE = np.array([1.0, -1.0, 1.0, -1.0])
LEG_FRONT = np.array([1.0, 1.0, -1.0, -1.0])

# --- geometry (a1.urdf) -----------------------------------------------------------------------
HIP_OFFSET_X = 0.183          # trunk centre to hip joint, x [m]
HIP_OFFSET_Y = 0.047          # trunk centre to hip joint, y [m]
THIGH_OFFSET_Y = 0.08505      # hip joint to thigh joint, y (outward) [m]
THIGH_LENGTH = 0.2            # thigh joint to calf joint [m]
CALF_LENGTH = 0.2             # calf joint to foot centre [m]
FOOT_RADIUS = 0.02            # foot collision sphere [m]
HIP_POSITIONS = np.stack([LEG_FRONT * HIP_OFFSET_X, LEG_SIDE * HIP_OFFSET_Y, np.zeros(4)], axis=1)

TOTAL_MASS = 12.458           # sum of the URDF's link masses [kg]
TRUNK_MASS = 4.713            # [kg]
TRUNK_INERTIA = np.array([    # about the trunk's centre of mass, trunk axes [kg m^2]
    [0.01683993, 8.3902e-05, 0.000597679],
    [8.3902e-05, 0.056579028, 2.5134e-05],
    [0.000597679, 2.5134e-05, 0.064713601],
])
GRAVITY = 9.81                # [m/s^2]

# --- limits (a1.urdf, per joint of one leg: hip, thigh, calf) ---------------------------------
_LEG_LOWER = np.array([-0.802851455917, -1.0471975512, -2.69653369433])
_LEG_UPPER = np.array([0.802851455917, 4.18879020479, -0.916297857297])
_LEG_TORQUE = np.array([20.0, 55.0, 55.0])
_LEG_VELOCITY = np.array([52.4, 28.6, 28.6])
JOINT_LOWER = np.tile(_LEG_LOWER, NUM_LEGS)
JOINT_UPPER = np.tile(_LEG_UPPER, NUM_LEGS)
TORQUE_LIMIT = np.tile(_LEG_TORQUE, NUM_LEGS)
VELOCITY_LIMIT = np.tile(_LEG_VELOCITY, NUM_LEGS)

# --- control (paper, Methods "Control Framework Overview"; authors' deployment code) -----------
KP = 25.0                     # joint PD proportional gain [N m/rad]
KD = 1.0                      # joint PD derivative gain [N m s/rad]
DAMPING_KD = 2.0              # Kd of the bridge's safe damping mode (Kp = 0) [N m s/rad]
ACTION_SCALE = 0.8            # q* = ACTION_SCALE * a + NOMINAL_Q (authors' code)
NOMINAL_LEG_Q = np.array([0.0, 0.75, -1.5])      # hip, thigh, calf [rad]
NOMINAL_Q = np.tile(NOMINAL_LEG_Q, NUM_LEGS)

# Base height of the nominal pose with the feet on flat ground (legs straight down the hips):
# thigh and calf hang at 0.75 and -0.75 rad from vertical; plus the foot radius.
NOMINAL_BASE_HEIGHT = float(
    THIGH_LENGTH * np.cos(NOMINAL_LEG_Q[1])
    + CALF_LENGTH * np.cos(NOMINAL_LEG_Q[1] + NOMINAL_LEG_Q[2])
    + FOOT_RADIUS
)
# Measured, not designed: in lta_sim's MuJoCo model (flat floor, foot friction 0.6) the nominal
# pose held under KP, KD sags within about 1.5 s from NOMINAL_BASE_HEIGHT to this height, nose
# up about 0.11 rad, the front feet having slid about 3 cm back; lower friction (0.5) lets it sit
# down and fall. The policies, not this open-loop pose, keep the robot up. Checked by
# lta_sim/test/test_backend.py.
STAND_BASE_HEIGHT = 0.264     # [m]
LEG_LENGTH = 0.4              # hip height h used by the Froude number (authors' code) [m]

# --- rates (see docs/design.md: what we run and why it differs from the paper's 1 kHz) ---------
PHYSICS_DT = 0.002            # physics step [s] (500 Hz); the PD law is applied every step
CONTROL_DECIMATION = 5        # physics steps per control tick -> 100 Hz, the paper's training rate
CONTROL_DT = PHYSICS_DT * CONTROL_DECIMATION

# --- fall detection ---------------------------------------------------------------------------
FALL_MIN_BASE_HEIGHT = 0.12   # base below this height above the terrain [m]
FALL_MAX_TILT = 1.0           # base tilt beyond this from upright [rad]
