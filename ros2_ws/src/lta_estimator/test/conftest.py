"""Synthetic, kinematically consistent sensor data: a base moving over four fixed feet."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from lta_estimator.kinematics import foot_positions, inverse_kinematics
from lta_core.rotations import quat_to_matrix
from lta_core.constants import FOOT_RADIUS, GRAVITY, NOMINAL_BASE_HEIGHT, NOMINAL_Q, TOTAL_MASS
from lta_core.state import SensorData

_EPS = 1e-4   # finite-difference step for rates [s]


@dataclass
class Truth:
    v_body: np.ndarray        # (N, 3)
    height: np.ndarray        # (N,)
    gravity_body: np.ndarray  # (N, 3)


def _rotation(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for (N, 3) angles, via quaternions."""
    half = rpy / 2
    c, s = np.cos(half), np.sin(half)
    w = c[:, 0] * c[:, 1] * c[:, 2] + s[:, 0] * s[:, 1] * s[:, 2]
    x = s[:, 0] * c[:, 1] * c[:, 2] - c[:, 0] * s[:, 1] * s[:, 2]
    y = c[:, 0] * s[:, 1] * c[:, 2] + s[:, 0] * c[:, 1] * s[:, 2]
    z = c[:, 0] * c[:, 1] * s[:, 2] - s[:, 0] * s[:, 1] * c[:, 2]
    return quat_to_matrix(np.stack([w, x, y, z], axis=1))


class FixedFeetMotion:
    """Base pose p(t) = p0 + v t + a sin(2 pi f t), attitude rpy(t) = rpy0 + r sin(2 pi f t).

    The feet stand level in the nominal stance under the base position at t = feet_time
    (choose it mid-run so they stay in reach), on flat ground, so q follows from inverse
    kinematics; rates come from central differences.
    """

    def __init__(
        self, velocity, amplitude=0.0, attitude=0.0, rpy0=0.0, frequency=1.0, feet_time=0.0,
        height=NOMINAL_BASE_HEIGHT,
    ):
        self.v = np.atleast_2d(np.asarray(velocity, dtype=float))
        n = len(self.v)
        self.a = np.broadcast_to(np.asarray(amplitude, dtype=float), (n, 3))
        self.r = np.broadcast_to(np.asarray(attitude, dtype=float), (n, 3))
        self.rpy0 = np.broadcast_to(np.asarray(rpy0, dtype=float), (n, 3))
        self.f = frequency
        self.p0 = np.tile([0.0, 0.0, height], (n, 1))
        # Level nominal stance under the base position at feet_time: flat ground.
        nominal = foot_positions(np.tile(NOMINAL_Q, (n, 1)))
        self.feet_world = self._pose(feet_time)[0][:, None, :] + nominal
        self.ground = self.feet_world[:, 0, 2] - FOOT_RADIUS

    def _pose(self, t: float):
        wave = np.sin(2 * np.pi * self.f * t)
        return self.p0 + self.v * t + self.a * wave, _rotation(self.rpy0 + self.r * wave)

    def _q(self, t: float) -> np.ndarray:
        p, rot = self._pose(t)
        return inverse_kinematics(np.einsum("nji,nlj->nli", rot, self.feet_world - p[:, None, :]))

    def sample(self, t: float) -> tuple[SensorData, Truth]:
        (p_m, r_m), (p, rot), (p_p, r_p) = self._pose(t - _EPS), self._pose(t), self._pose(t + _EPS)
        v_world = (p_p - p_m) / (2 * _EPS)
        a_world = (p_p - 2 * p + p_m) / _EPS**2
        # omega_B from R^T dR/dt = [omega]_x
        skew = np.einsum("nji,njk->nik", rot, (r_p - r_m) / (2 * _EPS))
        gyro = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
        accel = np.einsum("nji,nj->ni", rot, a_world + [0.0, 0.0, GRAVITY])
        n = len(p)
        sensor = SensorData(
            gyro=gyro,
            accelerometer=accel,
            q=self._q(t),
            q_dot=(self._q(t + _EPS) - self._q(t - _EPS)) / (2 * _EPS),
            tau=np.zeros((n, 12)),
            foot_force=np.full((n, 4), TOTAL_MASS * GRAVITY / 4),
        )
        truth = Truth(
            v_body=np.einsum("nji,nj->ni", rot, v_world),
            height=p[:, 2] - self.ground,
            gravity_body=rot[:, 2, :],
        )
        return sensor, truth


@pytest.fixture
def motion():
    return FixedFeetMotion
