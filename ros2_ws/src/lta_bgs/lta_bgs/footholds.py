"""Foot position references: Raibert-heuristic footholds and the swing-height profile.

Positions are in the base's yaw-aligned frame, relative to the base (x forward, y left), leg
order FL, FR, RL, RR. The nominal foot sits below the hip, outboard by the thigh offset:
(+-0.183, +-0.132) m for the A1, read from ``lta_core.constants``.
"""

from __future__ import annotations

import numpy as np
from lta_core import constants

NOMINAL_FOOT_XY = np.stack(
    [constants.HIP_POSITIONS[:, 0],
     constants.LEG_SIDE * (constants.HIP_OFFSET_Y + constants.THIGH_OFFSET_Y)],
    axis=1,
)                                                   # (4, 2) [m]
NOMINAL_FOOT_XY.setflags(write=False)

# omega_z x r for r = (x, y, 0) is omega_z * (-y, x): the tangential direction at each foot.
_TANGENT = np.stack([-NOMINAL_FOOT_XY[:, 1], NOMINAL_FOOT_XY[:, 0]], axis=1)


def raibert_offset(v_xy, yaw_rate, v_cmd, stance_time, base_height, gain: float, limit_xy):
    """Foothold offsets (N, 4, 2) from the nominal foot, clipped to +-limit_xy (2,) [m].

    Raibert heuristic as in the authors' code (DESIGN section 7), after MIT Cheetah 3 (Di Carlo
    et al., IROS 2018): with hip velocity v_hip = v + omega_z x r_hip,
        dx = v_hip_x T_st / 2 + k (v_hip_x - v_des_x) + (z / 2g) v_y omega_z_cmd
        dy = v_hip_y T_st / 2 + k (v_hip_y - v_des_y) - (z / 2g) v_x omega_z_cmd
    where v_des is the commanded hip velocity. The last term is the centripetal correction
    (z / 2g)(v x omega); the authors' code has + in dy, MIT's and the cross product have -.

    v_xy (N, 2), yaw_rate (N,): measured; v_cmd (N, 3) = [vx, vy, wz]; stance_time (N,) [s];
    base_height (N,) [m].
    """
    v_hip = v_xy[:, None, :] + yaw_rate[:, None, None] * _TANGENT
    v_des = v_cmd[:, None, :2] + v_cmd[:, None, 2:3] * _TANGENT
    centripetal = (base_height * v_cmd[:, 2] / (2.0 * constants.GRAVITY))[:, None] * np.stack(
        [v_xy[:, 1], -v_xy[:, 0]], axis=1)
    offset = (v_hip * (0.5 * stance_time)[:, None, None] + gain * (v_hip - v_des)
              + centripetal[:, None, :])
    return np.clip(offset, -limit_xy, limit_xy)


def smoothstep(t):
    """Cubic Bezier 3t^2 - 2t^3 on [0, 1]: zero slope at both ends (the authors' swing curve)."""
    return t * t * (3.0 - 2.0 * t)


def swing_height(swing_phase, apex: float, limit: float):
    """Foot height above the stance ground [m] over swing phase s in [0, 1].

    Rises on a smoothstep to the apex at mid-swing and falls back the same way, so the foot
    lifts off and touches down with zero vertical velocity; clipped to [0, limit].
    """
    return np.clip(apex * smoothstep(1.0 - np.abs(2.0 * swing_phase - 1.0)), 0.0, limit)
