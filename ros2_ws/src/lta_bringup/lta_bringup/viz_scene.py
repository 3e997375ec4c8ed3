"""What a 3D viewer draws of a recorded run, as arrays over its T ground-truth ticks: no ROS.

The shell (``lta_bringup.viz``) turns these into TF and marker messages. Frames:
- ``world``: MuJoCo's world frame (REP 103, z up);
- the URDF's links (``trunk`` is the base), placed by forward kinematics (``robot_model``);
- ``base_yaw``: at the base, rotated by its heading only. The BGS's foot references and the
  command live in it (``lta_bgs.footholds``), so its markers are drawn there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lta_core import constants

from lta_bringup.robot_model import quaternion_matrix

WORLD_FRAME = "world"
BASE_YAW_FRAME = "base_yaw"
ARROW_HEIGHT = 0.15     # velocity arrows start this far above the base, clear of the trunk [m]


@dataclass(frozen=True)
class TruthTrack:
    """The ground truth of T ticks (``lta_msgs/SimGroundTruth``). Legs FL, FR, RL, RR."""

    stamp_ns: np.ndarray            # (T,) header stamps, simulated time [ns]
    base_position: np.ndarray       # (T, 3) world [m]
    base_quaternion: np.ndarray     # (T, 4) world <- base, w x y z
    joint_q: np.ndarray             # (T, 12) MuJoCo qpos[7:], the URDF's joint order [rad]
    base_velocity: np.ndarray       # (T, 3) base linear velocity, world frame [m/s]
    base_height: np.ndarray         # (T,) above the terrain below the base [m]
    foot_position: np.ndarray       # (T, 4, 3) foot centres, world [m]
    foot_contact: np.ndarray        # (T, 4) bool


@dataclass(frozen=True)
class ReferenceTrack:
    """The BGS's references (``lta_msgs/GaitReference``) of R ticks. Legs FL, FR, RL, RR."""

    stamp_ns: np.ndarray            # (R,) header stamps [ns]
    contact_ref: np.ndarray         # (R, 4) bool, True = stance
    foot_ref: np.ndarray            # (R, 4, 3) p_x, p_y (base-yaw frame, from the base), p_z (height) [m]
    velocity_command: np.ndarray    # (R, 3) v_x, v_y [m/s], omega_z [rad/s] in the base-yaw frame


def playback_times(stamp_ns: np.ndarray) -> np.ndarray:
    """Stamps made non-decreasing across resets (the bridge restarts simulated time at each
    episode): after a step back, time goes on from the last stamp plus one median tick."""
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    if len(stamp_ns) < 2:
        return stamp_ns.copy()
    steps = np.diff(stamp_ns)
    tick = int(np.median(steps[steps > 0])) if (steps > 0).any() else 0
    jumps = np.where(steps < 0, tick - steps, 0)
    return stamp_ns + np.concatenate([[0], np.cumsum(jumps)])


def retime(log_ns: np.ndarray, known_log_ns: np.ndarray, known_time_ns: np.ndarray) -> np.ndarray:
    """Log times (wall clock) mapped onto playback time, linear between the known pairs of
    (log time, playback time) and held at the first and last."""
    origin = known_log_ns[0]    # subtract first: float64 keeps nanoseconds of a run, not of 1970
    return np.round(np.interp(np.asarray(log_ns) - origin, known_log_ns - origin,
                              known_time_ns.astype(float))).astype(np.int64)


def latest_at(stamp_ns: np.ndarray, query_ns: np.ndarray) -> np.ndarray:
    """Index of the last stamp <= each query (stamps sorted), -1 where there is none."""
    return np.searchsorted(stamp_ns, query_ns, side="right") - 1


def heading(wxyz: np.ndarray) -> np.ndarray:
    """(T,) yaw of world <- base rotations: the angle of the base's x axis in the ground plane."""
    rotation = quaternion_matrix(wxyz)
    return np.arctan2(rotation[..., 1, 0], rotation[..., 0, 0])


def base_yaw_pose(truth: TruthTrack) -> np.ndarray:
    """(T, 4, 4) world <- base_yaw: the base position, rotated about z by the heading."""
    yaw = heading(truth.base_quaternion)
    pose = np.zeros((len(yaw), 4, 4))
    pose[:, 0, 0] = pose[:, 1, 1] = np.cos(yaw)
    pose[:, 1, 0] = np.sin(yaw)
    pose[:, 0, 1] = -pose[:, 1, 0]
    pose[:, 2, 2] = pose[:, 3, 3] = 1.0
    pose[:, :3, 3] = truth.base_position
    return pose


def reference_feet(foot_ref: np.ndarray, base_height: np.ndarray) -> np.ndarray:
    """(T, 4, 3) reference foot centres in base_yaw. p_z is the height above the ground, which
    is taken to lie base_height below the base (exact on flat ground)."""
    z = -base_height[:, None] + constants.FOOT_RADIUS + foot_ref[..., 2]
    return np.concatenate([foot_ref[..., :2], z[..., None]], axis=-1)


def swing_apex_posts(foot_ref: np.ndarray, base_height: np.ndarray, apex: float) -> np.ndarray:
    """(T, 4, 2, 3) vertical segments in base_yaw from the ground under each reference foot up
    to the swing apex (foot centre height): how high the reference lifts a swing foot."""
    ground = np.concatenate([foot_ref[..., :2], np.repeat(-base_height[:, None, None], 4, axis=1)], -1)
    top = ground + np.array([0.0, 0.0, constants.FOOT_RADIUS + apex])
    return np.stack([ground, top], axis=-2)


def velocity_arrows(truth: TruthTrack, velocity_command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(T, 2, 3) start and end in base_yaw of the commanded and the actual planar velocity
    (1 m/s drawn 1 m long)."""
    yaw = heading(truth.base_quaternion)
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = truth.base_velocity[:, 0], truth.base_velocity[:, 1]
    actual = np.stack([c * vx + s * vy, -s * vx + c * vy], axis=-1)   # R_yaw^T v_world

    def arrow(v_xy):
        start = np.broadcast_to([0.0, 0.0, ARROW_HEIGHT], (len(v_xy), 3))
        return np.stack([start, start + np.pad(v_xy, ((0, 0), (0, 1)))], axis=1)

    return arrow(velocity_command[:, :2]), arrow(actual)


@dataclass(frozen=True)
class Scene:
    """Per ground-truth tick, what the markers show; the reference's arrays are those of the
    latest reference at or before the tick, and meaningless where ``has_reference`` is False."""

    base_yaw: np.ndarray            # (T, 4, 4) world <- base_yaw
    has_reference: np.ndarray       # (T,) bool
    reference_feet: np.ndarray      # (T, 4, 3) base_yaw
    reference_contact: np.ndarray   # (T, 4) bool
    swing_apex: np.ndarray          # (T, 4, 2, 3) base_yaw
    command_arrow: np.ndarray       # (T, 2, 3) base_yaw
    actual_arrow: np.ndarray        # (T, 2, 3) base_yaw


def build_scene(truth: TruthTrack, reference: ReferenceTrack, apex: float) -> Scene:
    # Matched in playback time: both streams restart their stamps at a reset.
    index = latest_at(playback_times(reference.stamp_ns), playback_times(truth.stamp_ns))
    has = index >= 0
    if has.any():
        r = np.maximum(index, 0)
        foot_ref, contact, command = reference.foot_ref[r], reference.contact_ref[r], reference.velocity_command[r]
    else:   # a recording without the BGS: the feet and the actual velocity only
        ticks = len(truth.stamp_ns)
        foot_ref, contact, command = np.zeros((ticks, 4, 3)), np.ones((ticks, 4), bool), np.zeros((ticks, 3))
    command_arrow, actual_arrow = velocity_arrows(truth, command)
    return Scene(base_yaw_pose(truth), has, reference_feet(foot_ref, truth.base_height), contact,
                 swing_apex_posts(foot_ref, truth.base_height, apex), command_arrow, actual_arrow)
