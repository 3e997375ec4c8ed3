"""The robot boundary: the one interface every user of a (simulated or real) A1 talks to.

Above it: the bridge (``lta_sim.bridge``), the training env, the estimator benchmark. Below it:
``lta_sim.backend.MujocoBackend`` (the reference), ``lta_core.ros.testing.FakeBackend`` (tests, no
MuJoCo), and one day a hardware backend (contract: docs/hardware_backend.md). This module imports
no simulator, so a backend that needs none does not load one. Decisions: docs/backend.md.
"""

from __future__ import annotations

import abc

import numpy as np

from lta_core.state import GroundTruth, SensorData


class Backend(abc.ABC):
    """N simulated (or real) A1s stepped together, one control period per ``step``.

    Attributes:
        num_envs:   N, the number of robots.
        control_dt: seconds of robot time one ``step`` advances.

    Arrays are numpy, batched over robots first; orders as in ``lta_core.constants`` (legs
    FL, FR, RL, RR; joints hip, thigh, calf); units SI; frames REP 103. ``reset``, ``push``,
    ``set_base_height`` and ``set_dynamics`` are the simulator's: a hardware backend does what
    docs/hardware_backend.md section 6 says (``NotImplementedError`` for what would move the robot).
    """

    num_envs: int
    control_dt: float

    @abc.abstractmethod
    def reset(
        self,
        seed: int | None = None,
        terrain: str | None = None,
        env_ids: np.ndarray | None = None,
        base_xy: np.ndarray | None = None,
        base_yaw: np.ndarray | None = None,
        q: np.ndarray | None = None,
    ) -> tuple[SensorData, GroundTruth]:
        """Put robots ``env_ids`` (all when None) at rest on the terrain.

        seed, terrain: the terrain and its noise seed; changing them needs env_ids None.
        base_xy:  (n, 2) spawn positions, world frame [m]; default the origin.
        base_yaw: (n,) spawn headings [rad]; default 0.
        q:        (n, 12) initial joint positions [rad]; default constants.NOMINAL_Q.
        The base is lowered until the feet rest on the terrain. Time restarts at 0 for those
        robots. Returns data for all N robots.
        """

    @abc.abstractmethod
    def step(
        self,
        q_target: np.ndarray,
        kp: np.ndarray | float | None = None,
        kd: np.ndarray | float | None = None,
    ) -> tuple[SensorData, GroundTruth]:
        """Hold q_target (N, 12) [rad] for one control period under the joint PD law.

        kp, kd: gains for this and later periods, scalar, (N,) or (N, 12); None keeps the
        current ones (initially constants.KP, constants.KD). kp = 0, kd = constants.DAMPING_KD
        is the damping mode. Returns the data at the end of the period.
        """

    @abc.abstractmethod
    def push(self, env_ids: np.ndarray, linear_velocity: np.ndarray,
             angular_velocity: np.ndarray | None = None) -> None:
        """Set the base velocity of robots env_ids: linear (n, 3) world frame [m/s], angular
        (n, 3) body frame [rad/s] (unchanged when None). Takes effect in the next ``step``."""

    @abc.abstractmethod
    def set_base_height(self, env_ids: np.ndarray, height: np.ndarray | float) -> None:
        """Lift (or lower) robots env_ids to ``height`` [m] above the terrain under the base and
        hold them still there: the next ``step`` drops them from rest."""

    @abc.abstractmethod
    def set_dynamics(self, env_ids: np.ndarray, foot_friction: np.ndarray | None = None,
                     trunk_mass_offset: np.ndarray | None = None) -> None:
        """Domain randomisation (Supplementary Table 4) of robots env_ids: the feet's sliding
        friction (n,) and the trunk mass plus an offset (n,) [kg]; None leaves one unchanged.
        Kept until changed again (a reset keeps them; a new terrain restores the model's)."""

    def close(self) -> None:
        """Release threads or hardware."""


class Viewable(abc.ABC):
    """Optional capability of a MuJoCo backend: its robots can be drawn (``lta_sim.viewer``).

    Kept apart from ``Backend`` so that nothing else above the boundary sees a MuJoCo object.
    """

    model: object  # mujoco.MjModel of the world robot 0 lives in (all robots share its layout)

    @abc.abstractmethod
    def fill_data(self, env_id: int, data) -> None:
        """Put robot env_id's current state into ``data`` (a ``mujoco.MjData`` of ``model``)."""
