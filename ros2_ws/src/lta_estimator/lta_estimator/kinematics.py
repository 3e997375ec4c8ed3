"""Batched leg kinematics of the Unitree A1 from the geometry in ``lta_core.constants``.

Each leg is hip (about body x), thigh and calf (both about y), as in ``a1.urdf``: the thigh
joint sits ``LEG_SIDE * THIGH_OFFSET_Y`` outward of the hip joint, the calf joint
``THIGH_LENGTH`` and the foot centre ``CALF_LENGTH`` further down their links. A positive
thigh angle swings the foot backward, and the nominal pose (0, 0.75, -1.5) puts the foot
centre straight below the thigh joint, 0.293 m down.

Positions are foot centres relative to the base origin in the body frame, shaped (N, 4, 3);
Jacobians are d p_leg / d q_leg per leg, shaped (N, 4, 3, 3) (rows x, y, z; columns hip,
thigh, calf). Joint vectors are (N, 12) in the constants' joint order.
"""

from __future__ import annotations

import numpy as np

from lta_core.constants import (
    CALF_LENGTH,
    HIP_POSITIONS,
    LEG_SIDE,
    NUM_LEGS,
    THIGH_LENGTH,
    THIGH_OFFSET_Y,
)

_OFFSET_Y = LEG_SIDE * THIGH_OFFSET_Y   # (4,) signed hip-to-thigh offset


def forward_kinematics(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot positions (N, 4, 3) and foot Jacobians (N, 4, 3, 3) for joint angles q (N, 12)."""
    legs = np.asarray(q, dtype=float).reshape(-1, NUM_LEGS, 3)
    q0, q1, q12 = legs[..., 0], legs[..., 1], legs[..., 1] + legs[..., 2]
    s0, c0 = np.sin(q0), np.cos(q0)
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q12), np.cos(q12)

    # Sagittal-plane foot position in the hip frame, before the hip roll.
    x = -THIGH_LENGTH * s1 - CALF_LENGTH * s12
    z = -THIGH_LENGTH * c1 - CALF_LENGTH * c12
    d = _OFFSET_Y

    # Element by element into preallocated arrays (nested np.stack is per-call overhead on one robot).
    pos = np.empty(x.shape + (3,))
    pos[..., 0], pos[..., 1], pos[..., 2] = x, c0 * d - s0 * z, s0 * d + c0 * z
    pos += HIP_POSITIONS

    dx1, dz1 = -THIGH_LENGTH * c1 - CALF_LENGTH * c12, THIGH_LENGTH * s1 + CALF_LENGTH * s12
    dx2, dz2 = -CALF_LENGTH * c12, CALF_LENGTH * s12
    jac = np.empty(x.shape + (3, 3))
    jac[..., 0, 0], jac[..., 0, 1], jac[..., 0, 2] = 0.0, dx1, dx2
    jac[..., 1, 0], jac[..., 1, 1], jac[..., 1, 2] = -s0 * d - c0 * z, -s0 * dz1, -s0 * dz2
    jac[..., 2, 0], jac[..., 2, 1], jac[..., 2, 2] = c0 * d - s0 * z, c0 * dz1, c0 * dz2
    return pos, jac


def foot_positions(q: np.ndarray) -> np.ndarray:
    """Foot centres relative to the base, body frame, (N, 4, 3)."""
    return forward_kinematics(q)[0]


def foot_velocities(q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """Foot-centre velocities relative to the base from joint motion, body frame, (N, 4, 3)."""
    jac = forward_kinematics(q)[1]
    return np.einsum("nlij,nlj->nli", jac, np.asarray(q_dot, dtype=float).reshape(-1, NUM_LEGS, 3))


def inverse_kinematics(feet: np.ndarray) -> np.ndarray:
    """Joint angles (N, 12) placing the foot centres at feet (N, 4, 3), body frame.

    Takes the branch of the nominal pose: foot below the hip, knee bent backward (calf < 0).
    Unreachable targets are clipped to the workspace boundary.
    """
    p = np.asarray(feet, dtype=float) - HIP_POSITIONS
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    d = _OFFSET_Y
    # Leg length in the hip's y-z plane after removing the lateral offset.
    z = -np.sqrt(np.maximum(py**2 + pz**2 - d**2, 0.0))
    q0 = np.arctan2(pz, py) - np.arctan2(z, d)
    q0 = (q0 + np.pi) % (2 * np.pi) - np.pi

    cos_knee = (px**2 + z**2 - THIGH_LENGTH**2 - CALF_LENGTH**2) / (2 * THIGH_LENGTH * CALF_LENGTH)
    q2 = -np.arccos(np.clip(cos_knee, -1.0, 1.0))
    q1 = np.arctan2(-px, -z) - np.arctan2(
        CALF_LENGTH * np.sin(q2), THIGH_LENGTH + CALF_LENGTH * np.cos(q2)
    )
    return np.stack([q0, q1, q2], axis=-1).reshape(p.shape[0], -1)
