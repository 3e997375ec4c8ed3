"""MuJoCo behind the robot boundary (``lta_core.backend_interface.Backend``), for 1 or N robots.

Everything above the boundary (the bridge, the training env, the estimator benchmark) sends
joint targets and PD gains once per control period and gets back sensor data sigma and
simulator truth, both batched (N, ...). A hardware backend for the real A1 implements the same
interface; docs/hardware_backend.md is its contract, docs/backend.md the boundary's decisions.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
from mujoco import rollout

from lta_core import constants as C
from lta_core.backend_interface import Backend, Viewable
from lta_sim.model import build_model, model_index, set_pd_gains
from lta_core.rotations import quat_to_matrix
from lta_core.state import GroundTruth, SensorData
from lta_sim.terrain import Terrain, make_terrain

CONTACT_FORCE_THRESHOLD = 1.0   # a foot is in contact above this normal force [N]

_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


class MujocoBackend(Backend, Viewable):
    """N A1s in MuJoCo, each in its own world (robots never meet), stepped by mujoco.rollout.

    Each robot has its own MjModel copy, so per-robot parameters (the PD gains, and later
    randomised masses or friction) are plain model fields. One ``step`` is one call into
    MuJoCo's C thread pool: ``decimation`` physics steps for all N robots, no Python loop.

    Timing. The data of the k-th step after a reset, sensors and truth alike, describes one
    instant, t = k * control_dt. The targets sent with a step act one physics step later than
    the data they answer: from t + physics_dt for one control period, a fixed actuation delay
    as a real robot has one (sensing, computing and sending take time). It is how MuJoCo
    samples sensors, at the start of a physics step, made into a delay instead of stale data.
    """

    def __init__(
        self,
        num_envs: int = 1,
        terrain: str = "flat",
        seed: int = 0,
        threads: int = 1,
        physics_dt: float = C.PHYSICS_DT,
        decimation: int = C.CONTROL_DECIMATION,
        contacts: str = "feet_trunk",
    ):
        self.num_envs = num_envs
        self.physics_dt = physics_dt
        self.decimation = decimation
        self.control_dt = physics_dt * decimation
        self.contacts = contacts
        self.threads = threads
        # nthread 0 runs on the calling thread; the pool persists between steps.
        self._pool = rollout.Rollout(nthread=threads if threads > 1 else 0)
        self._build(terrain, seed)
        self.reset()

    # --- set-up -------------------------------------------------------------------------------
    def _build(self, terrain: str, seed: int) -> None:
        self.terrain: Terrain = make_terrain(terrain, seed)
        self.model = build_model(self.terrain, physics_dt=self.physics_dt, contacts=self.contacts)
        self.models = [copy.copy(self.model) for _ in range(self.num_envs)]
        self.index = model_index(self.model)
        self._datas = [mujoco.MjData(self.model) for _ in range(max(self.threads, 1))]
        self._scratch = mujoco.MjData(self.model)
        m, n, dec = self.model, self.num_envs, self.decimation
        nstate = mujoco.mj_stateSize(m, _FULL)
        assert nstate == 1 + m.nq + m.nv           # full-physics state: time, qpos, qvel
        self._qpos = slice(1, 1 + m.nq)
        self._qvel = slice(1 + m.nq, 1 + m.nq + m.nv)
        self._state = np.zeros((n, nstate))        # where the next step starts
        self._warmstart = np.zeros((n, m.nv))
        self._ctrl = np.zeros((n, dec, m.nu))
        self._out_state = np.zeros((n, dec, nstate))
        self._out_sensor = np.zeros((n, dec, m.nsensordata))
        self._obs_state = np.zeros((n, nstate))    # the instant the returned data describes
        self._obs_sensor = np.zeros((n, m.nsensordata))
        self._kp = np.full((n, C.NUM_JOINTS), C.KP)
        self._kd = np.full((n, C.NUM_JOINTS), C.KD)
        self._foot_sites = [m.site(f"{leg}_foot").id for leg in C.LEG_NAMES]
        self._trunk = m.body(C.URDF_BASE_LINK).id
        # The URDF's fixed toe links are merged into the calves: a foot is a colliding sphere there.
        calves = [m.body(f"{leg}_lower").id for leg in C.LEG_NAMES]
        self._foot_geoms = np.flatnonzero(np.isin(m.geom_bodyid, calves) & (m.geom_contype > 0)
                                          & (m.geom_type == mujoco.mjtGeom.mjGEOM_SPHERE))
        assert len(self._foot_geoms) == C.NUM_LEGS

    def close(self) -> None:
        self._pool.close()

    # --- Backend ------------------------------------------------------------------------------
    def reset(self, seed=None, terrain=None, env_ids=None, base_xy=None, base_yaw=None, q=None):
        # A new terrain means new models: every robot's gains return to KP, KD.
        changed = (terrain not in (None, self.terrain.name)
                   or seed not in (None, self.terrain.seed))
        if changed:
            if env_ids is not None:
                raise ValueError("all robots share one terrain: change it with env_ids=None")
            self._build(terrain or self.terrain.name, self.terrain.seed if seed is None else seed)
        ids = self._ids(env_ids)
        k = len(ids)
        xy = np.zeros((k, 2)) if base_xy is None else np.asarray(base_xy, dtype=float)
        yaw = np.zeros(k) if base_yaw is None else np.asarray(base_yaw, dtype=float)
        q = np.tile(C.NOMINAL_Q, (k, 1)) if q is None else np.asarray(q, dtype=float)
        qpos = np.zeros((k, self.model.nq))
        qpos[:, 0:2] = xy
        qpos[:, 3] = np.cos(yaw / 2)
        qpos[:, 6] = np.sin(yaw / 2)
        qpos[:, self.index.joint_qpos] = q
        for row, i in enumerate(ids):
            # Per reset robot, not per step: forward kinematics for the spawn height, then one
            # physics step holding the spawn pose, which samples the data at t = 0.
            model, d = self.models[i], self._scratch
            d.qpos[:] = qpos[row]
            mujoco.mj_kinematics(model, d)
            feet = d.site_xpos[self._foot_sites]
            lift = self.terrain.height(feet[:, 0], feet[:, 1]) - (feet[:, 2] - C.FOOT_RADIUS)
            d.qpos[2] = lift.max()
            d.qvel[:] = 0
            d.ctrl[:] = q[row]          # zero torque in the data at t = 0
            d.qacc_warmstart[:] = 0     # nothing carried over from the last robot reset
            d.time = 0.0
            mujoco.mj_getState(model, d, self._obs_state[i], _FULL)
            mujoco.mj_step(model, d)
            self._obs_sensor[i] = d.sensordata
            mujoco.mj_getState(model, d, self._state[i], _FULL)
            self._warmstart[i] = d.qacc_warmstart
        return self._observe()

    def step(self, q_target, kp=None, kd=None):
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (self.num_envs, C.NUM_JOINTS):
            raise ValueError(f"q_target must be ({self.num_envs}, {C.NUM_JOINTS}), "
                             f"got {q_target.shape}")
        self._set_gains(kp, kd)
        self._ctrl[:] = q_target[:, None, :]
        self._pool.rollout(self.models, self._datas, self._state, self._ctrl,
                           nstep=self.decimation, initial_warmstart=self._warmstart,
                           state=self._out_state, sensordata=self._out_sensor, skip_checks=True)
        # The last physics step started on the control grid; its sensors were sampled there.
        before_last = self._out_state[:, -2] if self.decimation > 1 else self._state
        self._obs_state[:] = before_last
        self._obs_sensor[:] = self._out_sensor[:, -1]
        last = self._out_state[:, -1]
        # rollout starts each call from a zero warmstart unless given one. With the Euler
        # integrator qvel' = qvel + dt qacc exactly, so the last step's qacc, which a plain
        # mj_step loop would warm-start from, is recovered from the last two states.
        self._warmstart[:] = (last[:, self._qvel] - before_last[:, self._qvel]) / self.physics_dt
        self._state[:] = last
        return self._observe()

    def push(self, env_ids, linear_velocity, angular_velocity=None):
        ids = self._ids(env_ids)
        qvel = self._qvel.start
        self._state[ids, qvel:qvel + 3] = linear_velocity
        if angular_velocity is not None:
            self._state[ids, qvel + 3:qvel + 6] = angular_velocity
        self._warmstart[ids] = 0.0

    def set_base_height(self, env_ids, height):
        ids = self._ids(env_ids)
        qpos, qvel = self._qpos.start, self._qvel.start
        x, y = self._state[ids, qpos], self._state[ids, qpos + 1]
        self._state[ids, qpos + 2] = self.terrain.height(x, y) + height
        self._state[ids, qvel:qvel + 6] = 0.0
        self._warmstart[ids] = 0.0

    def set_dynamics(self, env_ids, foot_friction=None, trunk_mass_offset=None) -> None:
        ids = self._ids(env_ids)
        for row, i in enumerate(ids):  # per randomised robot at reset, never per step
            model = self.models[i]
            if foot_friction is not None:
                model.geom_friction[self._foot_geoms, 0] = foot_friction[row]
            if trunk_mass_offset is not None:
                model.body_mass[self._trunk] = self.model.body_mass[self._trunk] + trunk_mass_offset[row]

    # --- Viewable -----------------------------------------------------------------------------
    def fill_data(self, env_id: int, data: mujoco.MjData) -> None:
        mujoco.mj_setState(self.models[env_id], data, self._obs_state[env_id], _FULL)
        mujoco.mj_forward(self.models[env_id], data)

    # --- helpers ------------------------------------------------------------------------------
    def _ids(self, env_ids) -> np.ndarray:
        return np.arange(self.num_envs) if env_ids is None else np.atleast_1d(env_ids)

    def _set_gains(self, kp, kd) -> None:
        if kp is None and kd is None:
            return
        shape = (self.num_envs, C.NUM_JOINTS)

        def per_joint(g):
            g = np.asarray(g, dtype=float)
            return np.broadcast_to(g[:, None] if g.ndim == 1 else g, shape)

        new_kp = self._kp if kp is None else per_joint(kp)
        new_kd = self._kd if kd is None else per_joint(kd)
        # Gains live in each robot's model; only robots whose gains changed are rewritten.
        for i in np.flatnonzero(np.any((new_kp != self._kp) | (new_kd != self._kd), axis=1)):
            set_pd_gains(self.models[i], new_kp[i], new_kd[i])
        self._kp, self._kd = new_kp.copy(), new_kd.copy()

    def _observe(self) -> tuple[SensorData, GroundTruth]:
        # Copies, so what the caller holds does not change under the next step.
        ix, s, state = self.index, self._obs_sensor.copy(), self._obs_state.copy()
        qpos, qvel = state[:, self._qpos], state[:, self._qvel]
        n = self.num_envs
        rot = quat_to_matrix(qpos[:, 3:7])                    # world <- body
        lin_vel = qvel[:, 0:3]
        gravity_body = rot[:, 2, :]                           # world z in the body frame
        feet = s[:, ix.foot_position].reshape(n, C.NUM_LEGS, 3)
        # The ground the legs stand on, not the point below the base: over a bump the base is
        # as high above the robot's ground as anywhere (and it is the estimator's z_B).
        ground = self.terrain.height(feet[..., 0], feet[..., 1])
        base_height = qpos[:, 2] - ground.mean(axis=1)
        tilt = np.arccos(np.clip(gravity_body[:, 2], -1.0, 1.0))
        foot_force = s[:, ix.foot_force]
        sensors = SensorData(
            gyro=s[:, ix.gyro],
            accelerometer=s[:, ix.accelerometer],
            q=qpos[:, ix.joint_qpos],
            q_dot=qvel[:, ix.joint_qvel],
            tau=s[:, ix.tau],
            foot_force=foot_force,
        )
        truth = GroundTruth(
            base_position=qpos[:, 0:3],
            base_quaternion=qpos[:, 3:7],
            base_linear_velocity=lin_vel,
            base_linear_velocity_body=np.einsum("nji,nj->ni", rot, lin_vel),
            base_angular_velocity=qvel[:, 3:6],     # a free joint's is in the body frame
            gravity_body=gravity_body,
            base_height=base_height,
            foot_position=feet,
            foot_ground_height=ground,
            foot_velocity=s[:, ix.foot_velocity].reshape(n, C.NUM_LEGS, 3),
            foot_contact=foot_force > CONTACT_FORCE_THRESHOLD,
            qpos=qpos,
            qvel=qvel,
            fallen=((base_height < C.FALL_MIN_BASE_HEIGHT) | (tilt > C.FALL_MAX_TILT)
                    | (s[:, ix.trunk_force][:, 0] > 0.0)),
            time=state[:, 0],
        )
        return sensors, truth
