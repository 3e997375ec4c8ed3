"""Batched arrays that cross the backend boundary: sensor data sigma and simulator truth.

Every field is shaped (N, ...) for N robots; a node uses N = 1. Orders as in
``lta_core.constants`` (legs FL, FR, RL, RR; joints hip, thigh, calf).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np


@dataclass
class SensorData:
    """sigma (paper, Policy Training): what a real A1 measures."""

    gyro: np.ndarray            # (N, 3) base angular velocity, body frame [rad/s]
    accelerometer: np.ndarray   # (N, 3) specific force, body frame [m/s^2]
    q: np.ndarray               # (N, 12) joint positions [rad]
    q_dot: np.ndarray           # (N, 12) joint velocities [rad/s]
    tau: np.ndarray             # (N, 12) applied joint torques [N m]
    foot_force: np.ndarray      # (N, 4) normal contact force per foot [N]


@dataclass
class GroundTruth:
    """Simulator truth: for the no-estimator ablation, rewards, evaluation and replay."""

    base_position: np.ndarray       # (N, 3) world frame [m]
    base_quaternion: np.ndarray     # (N, 4) w, x, y, z; world <- body
    base_linear_velocity: np.ndarray    # (N, 3) world frame [m/s]
    base_linear_velocity_body: np.ndarray  # (N, 3) body frame [m/s]
    base_angular_velocity: np.ndarray   # (N, 3) body frame [rad/s]
    gravity_body: np.ndarray        # (N, 3) unit world z axis in the body frame
    base_height: np.ndarray         # (N,) above the mean terrain height under the feet [m]
    foot_position: np.ndarray       # (N, 4, 3) world frame [m]
    foot_ground_height: np.ndarray  # (N, 4) terrain height under each foot [m]
    foot_velocity: np.ndarray       # (N, 4, 3) world frame [m/s]
    foot_contact: np.ndarray        # (N, 4) bool
    qpos: np.ndarray                # (N, nq) MuJoCo qpos
    qvel: np.ndarray                # (N, nv) MuJoCo qvel
    fallen: np.ndarray              # (N,) bool, base too low or too tilted, or trunk on the ground
    time: np.ndarray                # (N,) simulated time since reset [s]


def merge_rows(mask: np.ndarray, new, old):
    """A dataclass of per-robot arrays (first axis N, nested dataclasses likewise): the rows of
    ``new`` where ``mask`` (N,) is True, those of ``old`` elsewhere."""
    values = {}
    for f in dataclasses.fields(old):
        a, b = getattr(new, f.name), getattr(old, f.name)
        if dataclasses.is_dataclass(a):
            values[f.name] = merge_rows(mask, a, b)
        else:
            a = np.asarray(a)
            values[f.name] = np.where(mask.reshape(-1, *(1,) * (a.ndim - 1)), a, b)
    return type(old)(**values)


def advance_only(active: np.ndarray, arrays: list[tuple[object, str]], advance):
    """Call ``advance()`` for every robot, then put back the rows of the robots not ``active``
    (N,) in each per-robot state array ``getattr(owner, name)`` (into copies): a masked update.
    Returns what ``advance`` returns; its rows for the inactive robots are to be discarded."""
    saved = [getattr(owner, name).copy() for owner, name in arrays]
    out = advance()
    keep = ~np.asarray(active, dtype=bool)
    for (owner, name), before in zip(arrays, saved):
        array = getattr(owner, name).copy()
        array[keep] = before[keep]
        setattr(owner, name, array)
    return out
