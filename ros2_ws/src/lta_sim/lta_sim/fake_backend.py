"""A stand-in Backend for tests of the code above the boundary: no physics, no MuJoCo.

Its robots stand still on flat ground in the nominal stance and hold whatever joint targets
they are sent, exactly and at once; the data is consistent with that: zero velocities, the
accelerometer reading +g, each foot carrying a quarter of the weight. Pushes and lifts are
recorded in ``pushes`` and ``lifts`` and otherwise ignored.
"""

from __future__ import annotations

import numpy as np

from lta_sim import constants as C
from lta_sim.backend import Backend
from lta_sim.state import GroundTruth, SensorData


class FakeBackend(Backend):
    def __init__(self, num_envs: int = 1, control_dt: float = C.CONTROL_DT):
        self.num_envs = num_envs
        self.control_dt = control_dt
        self.pushes: list[tuple[np.ndarray, np.ndarray]] = []
        self.lifts: list[tuple[np.ndarray, np.ndarray]] = []
        self.reset()

    def reset(self, seed=None, terrain=None, env_ids=None, base_xy=None, base_yaw=None, q=None):
        ids = np.arange(self.num_envs) if env_ids is None else np.atleast_1d(env_ids)
        if env_ids is None:
            self._q = np.tile(C.NOMINAL_Q, (self.num_envs, 1))
            self._xy = np.zeros((self.num_envs, 2))
            self._time = np.zeros(self.num_envs)
        self._q[ids] = C.NOMINAL_Q if q is None else q
        self._xy[ids] = 0.0 if base_xy is None else base_xy
        self._time[ids] = 0.0
        return self._observe()

    def step(self, q_target, kp=None, kd=None):
        self._q = np.array(q_target, dtype=float).reshape(self.num_envs, C.NUM_JOINTS)
        self._time = self._time + self.control_dt
        return self._observe()

    def push(self, env_ids, linear_velocity, angular_velocity=None):
        self.pushes.append((np.atleast_1d(env_ids), np.asarray(linear_velocity)))

    def set_base_height(self, env_ids, height):
        self.lifts.append((np.atleast_1d(env_ids), np.asarray(height)))

    def _observe(self) -> tuple[SensorData, GroundTruth]:
        n, zeros3 = self.num_envs, np.zeros((self.num_envs, 3))
        up = np.tile([0.0, 0.0, 1.0], (n, 1))
        base = np.column_stack([self._xy, np.full(n, C.NOMINAL_BASE_HEIGHT)])
        stance = C.HIP_POSITIONS + np.stack(
            [np.zeros(4), C.LEG_SIDE * C.THIGH_OFFSET_Y, np.full(4, C.FOOT_RADIUS)], axis=1)
        feet = stance[None] + np.column_stack([self._xy, np.zeros(n)])[:, None, :]
        sensors = SensorData(
            gyro=zeros3.copy(),
            accelerometer=C.GRAVITY * up,
            q=self._q.copy(),
            q_dot=np.zeros((n, C.NUM_JOINTS)),
            tau=np.zeros((n, C.NUM_JOINTS)),
            foot_force=np.full((n, C.NUM_LEGS), C.TOTAL_MASS * C.GRAVITY / C.NUM_LEGS),
        )
        truth = GroundTruth(
            base_position=base,
            base_quaternion=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
            base_linear_velocity=zeros3.copy(),
            base_linear_velocity_body=zeros3.copy(),
            base_angular_velocity=zeros3.copy(),
            gravity_body=up,
            base_height=base[:, 2].copy(),
            foot_position=feet,
            foot_velocity=np.zeros((n, C.NUM_LEGS, 3)),
            foot_contact=np.ones((n, C.NUM_LEGS), dtype=bool),
            qpos=np.column_stack([base, np.tile([1.0, 0, 0, 0], (n, 1)), self._q]),
            qvel=np.zeros((n, 6 + C.NUM_JOINTS)),
            fallen=np.zeros(n, dtype=bool),
            time=self._time.copy(),
        )
        return sensors, truth
