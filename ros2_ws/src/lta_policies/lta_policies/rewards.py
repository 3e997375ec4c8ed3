"""The locomotion reward r_L (paper, Methods "Locomotion Policy"), one pure function per term.

    r_L = w_eta r_eta + w_vcmd r_vcmd + w_f r_f + w_stab r_stab,   w = (-1.5, 15, -10, -5)

Each term is computed as the paper writes it; the only additions are the inner scales of the
sub-terms of r_eta (the paper gives none, and unscaled the squared jerk alone is ~1e10 per tick
at 100 Hz under exploration), a fall penalty, and the sign of the orientation term of r_stab (see ``stability``). All are
recorded in docs/design.md. No function here changes any state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lta_policies.metrics import psi


@dataclass(frozen=True)
class RewardWeights:
    efficiency: float = -1.5      # w_eta
    velocity: float = 15.0        # w_vcmd
    gait: float = -10.0           # w_f
    stability: float = -5.0       # w_stab
    # Inner scales of r_eta's sub-terms (ours): each is O(0.1-1) on a walking robot.
    jerk_scale: float = 1e-10
    torque_scale: float = 1e-3
    action_rate_scale: float = 1.0
    # Inner scale of r_vcmd's error (ours): psi(||e||^2) is flat to ~0.5 m/s (psi = 0.94 at
    # 0.5), so unscaled a robot 0.4 m/s off its command earns 97 % of the reward. With 0.4 the
    # kernel is 0.94 at 0.2 m/s, 0.69 at 0.3 and 0.24 at 0.4: the error is paid where it lies.
    velocity_scale: float = 0.4
    # Ours, off by default: r_vcmd - this x ||v - v_cmd|| (m/s, rad/s). The kernel is flat both near
    # zero (0.1 m/s off keeps 99.6 % at 0.4) and beyond ~0.8 m/s off (nothing left to lose), so a
    # π_L that fell 1 m/s short of 2.5 m/s had no gradient back to speed (session 10); the slope
    # pays every error, small and large.
    velocity_linear: float = 0.0
    # Ours: the norm of that slope, 2 (Euclidean) or 1 (|e_x| + |e_y| + |e_yaw|, the sum cmd_err
    # measures). Under the 2-norm an axis whose error is small beside another's is hardly paid
    # (d||e||/de_y = e_y / ||e||): π_L turned with a 0.13 m/s outward slip in Figure 4 where the x
    # error was 0.3 (session 18); the 1-norm pays each axis its own slope.
    velocity_linear_norm: int = 2
    # Ours: paid once on a fall. Early in training every term but r_vcmd is a penalty, so
    # without it ending an episode by falling would pay; at 20 the sharper velocity kernel
    # bought speed with falls (Figure 3a flat: 15-29 falls), hence several episodes' return.
    fall_penalty: float = 100.0
    # Ours, off by default (None: the paper's r_f): the feet's height error divided by this [m]
    # and added again, so that a swing foot kept on the ground is paid for beyond its contact
    # mismatch. In metres squared alone a foot 9 cm short of the apex costs 0.008, against 1 for
    # one mismatched contact; on rough ground π_L learnt to leave swing feet down (session 7).
    swing_height_scale: float | None = None
    # Ours, with swing_height_scale only (None: two-sided): the added term pays only a foot below
    # min(z_ref, this) [m], so a swing foot must clear this much but no gait is asked to jump to
    # its full apex (pronk's 9 cm apex is a jump of all four feet: flat falls in session 7).
    swing_height_floor: float | None = None


def efficiency(jerk: np.ndarray, tau: np.ndarray, action: np.ndarray, last_action: np.ndarray,
               w: RewardWeights) -> np.ndarray:
    """r_eta = ||q'''||^2 + ||tau||^2 + ||q* - q*_{t-1}||, each sub-term scaled."""
    return (w.jerk_scale * np.square(jerk).sum(-1) + w.torque_scale * np.square(tau).sum(-1)
            + w.action_rate_scale * np.linalg.norm(action - last_action, axis=-1))


def velocity_tracking(v_planar: np.ndarray, v_cmd: np.ndarray, scale: float = 1.0, linear: float = 0.0,
                      linear_norm: int = 2) -> np.ndarray:
    """r_vcmd = psi(||v_B - v_cmd||^2 / scale^2) - linear ||v_B - v_cmd||_p, v = [v_x, v_y, omega_z]
    (eq. veltrackrew; scale, the linear slope and its norm p = ``linear_norm`` ours)."""
    if linear_norm not in (1, 2):
        raise ValueError(f"linear_norm must be 1 or 2, got {linear_norm}")
    error = v_planar - v_cmd
    r_vcmd = psi(np.square(error / scale).sum(-1))
    return r_vcmd - linear * np.linalg.norm(error, ord=linear_norm, axis=-1) if linear else r_vcmd


def gait_tracking(contact: np.ndarray, contact_ref: np.ndarray, feet: np.ndarray, feet_ref: np.ndarray,
                  height_scale: float | None = None, height_floor: float | None = None) -> np.ndarray:
    """r_f = |c_err| + sum_i ||p_i - p_i_ref||^2; feet (N, 4, 3) in the BGS reference frame.
    With ``height_scale`` (ours) also + sum_i ((z_i - z_i_ref) / height_scale)^2, or with
    ``height_floor`` + sum_i (max(min(z_i_ref, height_floor) - z_i, 0) / height_scale)^2."""
    mismatched = (contact != contact_ref).sum(-1)
    r_f = mismatched + np.square(feet - feet_ref).sum((-1, -2))
    if height_scale is not None:
        z, z_ref = feet[..., 2], feet_ref[..., 2]
        error = z - z_ref if height_floor is None else np.maximum(np.minimum(z_ref, height_floor) - z, 0.0)
        r_f = r_f + np.square(error / height_scale).sum(-1)
    return r_f


def stability(stance_foot_velocity: np.ndarray, stance: np.ndarray, omega_xy: np.ndarray,
              tilt_error: np.ndarray, height_error: np.ndarray, q_hip: np.ndarray) -> np.ndarray:
    """r_stab = sum_stance ||p_dot_i||^2 + ||omega_xy||^2 - psi(tilt^2) - psi(dz^2) + ||q_hip||^2.

    The paper prints +psi for the orientation term; as a penalty (w_stab < 0) that would reward
    tilting, against the term's stated aim, so it takes the height term's sign.
    """
    slip = (np.square(stance_foot_velocity).sum(-1) * stance).sum(-1)
    return (slip + np.square(omega_xy).sum(-1) - psi(np.square(tilt_error)) - psi(np.square(height_error))
            + np.square(q_hip).sum(-1))
