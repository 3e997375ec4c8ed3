"""Batched linear Kalman filter for base velocity and height: IMU prediction, leg-kinematics update.

After the linear KF of MIT Cheetah 3 (G. Bledt, M. J. Powell, B. Katz, J. Di Carlo,
P. M. Wensing, S. Kim, "MIT Cheetah 3: Design and Control of a Robust, Dynamic Quadruped
Robot", IROS 2018; the estimator used by J. Di Carlo et al., "Dynamic Locomotion in the MIT
Cheetah 3 Through Convex Model-Predictive Control", IROS 2018), reduced to the states a policy
needs: the Cheetah filter also carries the base and foot positions, here the height
above the stance feet is measured directly, so x = [v_W (3), z (1)].

Process (world frame, yaw of the attitude filter), with a_W = R_hat f - g e_z from the
accelerometer:

    v+ = v + dt a_W,      z+ = z + dt v_z + dt^2/2 a_W,z
    Q  = G G^T accel_std^2 + diag(0, 0, 0, height_walk_std^2 dt),   G = [dt I; dt^2/2 e_z^T]

(the height random walk lets z follow the ground when the feet step onto higher terrain).

Measurements, per foot i with body-frame position p_i and Jacobian J_i, assuming the foot does
not slip (Cheetah 3's stance model):

    v_i = -R_hat (omega x p_i + J_i q_dot_i)   measures v,   variance foot_velocity_std^2 * m_i
    z_i = -(R_hat p_i)_z + foot radius         measures z,   variance foot_height_std^2 * m_i

with m_i = min(1 / trust_i, swing_inflation), the trust of velocity and of height each its own
(contact.py). A foot in swing (trust 0) is effectively ignored,
as Cheetah 3 does by raising the covariance of swing legs, and a lightly loaded foot is trusted
in proportion to its load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_STATE = 4


@dataclass(frozen=True)
class VelocityKFParams:
    # IMU acceleration after gravity removal [m/s^2]: tilt error times g, and the simulator's
    # accelerometer is one sample per control period, which aliases (measured 0.2-0.9 m/s^2
    # RMS against the true mean acceleration while the joints sweep).
    accel_std: float = 1.0
    height_walk_std: float = 0.05      # ground-height random walk under the feet [m/sqrt(s)]
    foot_velocity_std: float = 0.1     # stance-foot kinematic velocity [m/s]
    foot_height_std: float = 0.01      # stance-foot kinematic height [m]
    swing_inflation: float = 1e6       # variance factor of a foot with zero trust [-]
    init_velocity_std: float = 0.2     # after a reset [m/s]
    init_height_std: float = 0.05      # after a reset [m]


class VelocityKF:
    """x = [v_W, z] and its covariance for N robots."""

    def __init__(self, num_envs: int, dt: float, params: VelocityKFParams):
        self.dt = dt
        self.params = params
        self.x = np.zeros((num_envs, _STATE))
        self.P = np.zeros((num_envs, _STATE, _STATE))

        self._F = np.eye(_STATE)
        self._F[3, 2] = dt
        g = np.zeros((_STATE, 3))
        g[:3] = dt * np.eye(3)
        g[3, 2] = 0.5 * dt**2
        self._Q = params.accel_std**2 * g @ g.T
        self._Q[3, 3] += params.height_walk_std**2 * dt
        self._P0 = np.diag([params.init_velocity_std**2] * 3 + [params.init_height_std**2])

    def reset(self, mask: np.ndarray, height: np.ndarray) -> None:
        """Masked robots restart at rest at the given height (N,)."""
        self.x[mask] = 0.0
        self.x[mask, 3] = height[mask]
        self.P[mask] = self._P0

    def predict(self, accel_world: np.ndarray) -> None:
        """Propagate one period with the world-frame base acceleration (N, 3)."""
        dt = self.dt
        self.x[:, 3] += dt * self.x[:, 2] + 0.5 * dt**2 * accel_world[:, 2]
        self.x[:, :3] += dt * accel_world
        self.P = self._F @ self.P @ self._F.T + self._Q

    def update(
        self,
        foot_velocity: np.ndarray,
        foot_height: np.ndarray,
        velocity_trust: np.ndarray,
        height_trust: np.ndarray,
    ) -> None:
        """Fuse base velocities (N, 4, 3) and heights (N, 4) implied by each foot, as far as
        each foot's trust (N, 4) in [0, 1] says.

        Every measurement observes one state directly and their noises are independent, so
        H^T R^-1 H is diagonal and the Kalman update is done in its information form,
        P+ = (P^-1 + H^T R^-1 H)^-1, x+ = x + P+ H^T R^-1 (z - H x): 4 x 4 solves instead of
        16 x 16 (the same estimate as the textbook gain form).
        """
        p = self.params
        floor = 1.0 / p.swing_inflation
        w_v = np.maximum(velocity_trust, floor) / p.foot_velocity_std**2   # 1 / variance
        w_z = np.maximum(height_trust, floor) / p.foot_height_std**2
        info = np.concatenate([np.repeat(w_v.sum(axis=1, keepdims=True), 3, axis=1),
                               w_z.sum(axis=1, keepdims=True)], axis=1)  # diag of H^T R^-1 H
        pull = np.concatenate(
            [
                np.einsum("nl,nli->ni", w_v, foot_velocity - self.x[:, None, :3]),
                np.sum(w_z * (foot_height - self.x[:, 3:]), axis=1, keepdims=True),
            ],
            axis=1,
        )                                                                  # H^T R^-1 (z - H x)
        # (P^-1 + D)^-1 = (I + P D)^-1 P
        self.P = np.linalg.solve(np.eye(_STATE) + self.P * info[:, None, :], self.P)
        self.P = 0.5 * (self.P + self.P.transpose(0, 2, 1))
        self.x += np.einsum("nij,nj->ni", self.P, pull)
