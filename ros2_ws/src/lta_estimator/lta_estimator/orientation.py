"""Batched attitude filter from gyro and accelerometer: Mahony's explicit complementary filter.

R. Mahony, T. Hamel, J.-M. Pflimlin, "Nonlinear Complementary Filters on the Special
Orthogonal Group", IEEE Trans. Automatic Control 53(5), 2008, eq. (32) with one vector
measurement (gravity):

    w_mes = v x v_hat,           v = f / |f|,  v_hat = R_hat^T e_z
    dR_hat/dt = R_hat [gyro - b_hat + k_P w_mes]_x,     db_hat/dt = -k_I w_mes

The accelerometer measures specific force f = R^T (a + g e_z), which points up only while
the base does not accelerate; its gain is scaled down as |f| leaves g (e.g. in flight, where
f ~ 0). A filter starts level with its first accelerometer sample: a robot that is
accelerating then starts off by about |a| / g rad, which decays with the time constant 1 / k_P.
Yaw is not observable from gravity: it integrates the gyro and drifts.

Quaternions are (w, x, y, z), world <- body, shaped (N, 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lta_core.rotations import cross, quat_to_matrix

from lta_core.constants import GRAVITY


@dataclass(frozen=True)
class OrientationParams:
    kp: float = 0.2            # accelerometer correction gain k_P [rad/s]; see benchmark
    ki: float = 0.02           # gyro bias gain k_I [1/s^2]
    accel_band: float = 0.3    # gain falls linearly to 0 as | |f|/g - 1 | grows to this [-]
    bias_limit: float = 0.1    # |b_hat| per axis is clipped to this [rad/s]


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (..., 4) quaternions."""
    # Element by element into one array, as rotations.quat_to_matrix: for the node's one robot
    # numpy's per-call overhead is the cost (moveaxis and stack were half of this filter's time).
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    w = aw * bw - ax * bx - ay * by - az * bz
    out = np.empty(w.shape + (4,))   # the broadcast shape, without np.broadcast_shapes' cost
    out[..., 0] = w
    out[..., 1] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 2] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 3] = aw * bz + ax * by - ay * bx + az * bw
    return out


def quat_from_up(up_body: np.ndarray) -> np.ndarray:
    """Zero-yaw quaternions (N, 4) whose body frame sees the world z axis along up_body (N, 3)."""
    ux, uy, uz = np.moveaxis(up_body, -1, 0)
    roll = np.arctan2(uy, uz)
    pitch = np.arctan2(-ux, np.hypot(uy, uz))
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    # R = R_y(pitch) R_x(roll)
    return np.stack([cp * cr, cp * sr, sp * cr, -sp * sr], axis=-1)


class MahonyFilter:
    """Attitude of N bases; call reset() for a robot before its first update()."""

    def __init__(self, num_envs: int, dt: float, params: OrientationParams):
        self.dt = dt
        self.params = params
        self.quaternion = np.tile([1.0, 0.0, 0.0, 0.0], (num_envs, 1))
        self.bias = np.zeros((num_envs, 3))

    def reset(self, mask: np.ndarray, accelerometer: np.ndarray) -> None:
        """Start the masked robots level with gravity as measured by f, zero yaw, zero bias.

        A robot whose f is far from g (thrown, in free fall) starts upright instead.
        """
        norm = np.linalg.norm(accelerometer, axis=1)
        usable = (np.abs(norm / GRAVITY - 1.0) < self.params.accel_band)[:, None]
        up = np.where(usable, accelerometer / np.maximum(norm, 1e-9)[:, None], [0.0, 0.0, 1.0])
        self.quaternion[mask] = quat_from_up(up)[mask]
        self.bias[mask] = 0.0

    def update(self, gyro: np.ndarray, accelerometer: np.ndarray) -> np.ndarray:
        """Advance one period dt; returns the bias-corrected angular velocity (N, 3)."""
        p = self.params
        norm = np.linalg.norm(accelerometer, axis=1, keepdims=True)
        weight = np.clip(1.0 - np.abs(norm / GRAVITY - 1.0) / p.accel_band, 0.0, 1.0)
        measured_up = accelerometer / np.maximum(norm, 1e-9)
        w_mes = weight * cross(measured_up, self.up_body())

        omega = gyro - self.bias
        self.bias = np.clip(self.bias - p.ki * self.dt * w_mes, -p.bias_limit, p.bias_limit)

        # Exact quaternion integration of a constant rate over dt.
        rate = omega + p.kp * w_mes
        speed = np.linalg.norm(rate, axis=1, keepdims=True)
        angle = speed * self.dt
        axis = rate / np.maximum(speed, 1e-12)
        delta = np.concatenate([np.cos(angle / 2), np.sin(angle / 2) * axis], axis=1)
        quat = quat_multiply(self.quaternion, delta)
        self.quaternion = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        return omega

    def up_body(self) -> np.ndarray:
        """World z axis in the body frame, R^T e_z, (N, 3): the last row of R."""
        return quat_to_matrix(self.quaternion)[:, 2, :]
