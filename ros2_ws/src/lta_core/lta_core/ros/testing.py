"""Helpers for the tests of every package: a fake robot backend, nodes in-process on one executor."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from lta_core import constants as C
from lta_core.backend_interface import Backend
from lta_core.state import GroundTruth, SensorData


class FakeBackend(Backend):
    """A deterministic stand-in for ``MujocoBackend`` (no MuJoCo, no contacts, no terrain), for
    tests of what sits above the boundary, with the same fields and shapes.

    Each joint is a body of inertia ``JOINT_INERTIA`` under the PD law clipped at the effort
    limits, integrated once per control period (semi-implicit Euler); ``tau`` is the law at the
    returned ``q``, ``q_dot``, as the contract asks. The base stays upright, moves with the
    velocity a ``push`` gives it, and is ``fallen`` only below ``FALL_MIN_BASE_HEIGHT`` (put there
    by ``set_base_height``); the feet stand under the hips and carry the weight. Every call's
    arguments are kept (``steps``, ``resets``, ``foot_friction``, ``trunk_mass_offset``).
    """

    JOINT_INERTIA = 0.1  # [kg m^2]; stable up to the bridge's highest gains at 100 Hz

    def __init__(self, num_envs: int = 1, control_dt: float = C.CONTROL_DT) -> None:
        self.num_envs, self.control_dt = num_envs, control_dt
        n = num_envs
        self.steps: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (q_target, kp, kd), (N, 12) each
        self.resets: list[dict] = []                                         # the arguments of each reset
        self.foot_friction = np.full(n, np.nan)       # NaN: never randomised
        self.trunk_mass_offset = np.zeros(n)
        self.kp, self.kd = np.full((n, C.NUM_JOINTS), C.KP), np.full((n, C.NUM_JOINTS), C.KD)
        self.q, self.q_dot, self.q_target = (np.zeros((n, C.NUM_JOINTS)) for _ in range(3))
        self.base, self.yaw = np.zeros((n, 3)), np.zeros(n)
        self.velocity, self.omega = np.zeros((n, 3)), np.zeros((n, 3))   # world frame, body frame
        self.time = np.zeros(n)
        self.reset()

    def reset(self, seed=None, terrain=None, env_ids=None, base_xy=None, base_yaw=None, q=None):
        self.resets.append({"seed": seed, "terrain": terrain, "env_ids": env_ids})
        ids = self._ids(env_ids)
        self.q[ids] = self.q_target[ids] = C.NOMINAL_Q if q is None else q  # at rest: no torque
        self.q_dot[ids] = self.velocity[ids] = self.omega[ids] = self.time[ids] = 0.0
        self.base[ids, :2] = 0.0 if base_xy is None else base_xy
        self.base[ids, 2] = C.NOMINAL_BASE_HEIGHT
        self.yaw[ids] = 0.0 if base_yaw is None else base_yaw
        return self._observe()

    def step(self, q_target, kp=None, kd=None):
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (self.num_envs, C.NUM_JOINTS):
            raise ValueError(f"q_target must be ({self.num_envs}, {C.NUM_JOINTS}), got {q_target.shape}")
        shape = q_target.shape
        for name, gain in (("kp", kp), ("kd", kd)):
            if gain is not None:
                g = np.asarray(gain, dtype=float)
                setattr(self, name, np.broadcast_to(g[:, None] if g.ndim == 1 else g, shape).copy())
        self.steps.append((q_target.copy(), self.kp.copy(), self.kd.copy()))
        self.q_target = q_target.copy()
        self.q_dot += self.control_dt * self._torque() / self.JOINT_INERTIA
        self.q += self.control_dt * self.q_dot
        self.base += self.control_dt * self.velocity
        self.time += self.control_dt
        return self._observe()

    def push(self, env_ids, linear_velocity, angular_velocity=None):
        ids = self._ids(env_ids)
        self.velocity[ids] = linear_velocity
        if angular_velocity is not None:
            self.omega[ids] = angular_velocity

    def set_base_height(self, env_ids, height):
        ids = self._ids(env_ids)
        self.base[ids, 2] = height
        self.velocity[ids] = self.omega[ids] = 0.0

    def set_dynamics(self, env_ids, foot_friction=None, trunk_mass_offset=None):
        ids = self._ids(env_ids)
        if foot_friction is not None:
            self.foot_friction[ids] = foot_friction
        if trunk_mass_offset is not None:
            self.trunk_mass_offset[ids] = trunk_mass_offset

    def _ids(self, env_ids) -> np.ndarray:
        return np.arange(self.num_envs) if env_ids is None else np.atleast_1d(env_ids)

    def _torque(self) -> np.ndarray:
        return np.clip(self.kp * (self.q_target - self.q) - self.kd * self.q_dot, -C.TORQUE_LIMIT, C.TORQUE_LIMIT)

    def _observe(self) -> tuple[SensorData, GroundTruth]:
        n = self.num_envs
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        rot = np.zeros((n, 3, 3))                       # world <- body: a turn about z
        rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
        quaternion = np.stack([np.cos(self.yaw / 2), 0 * c, 0 * c, np.sin(self.yaw / 2)], axis=1)
        feet = self.base[:, None, :] + np.einsum("nij,lj->nli", rot, C.HIP_POSITIONS)
        feet[..., 2] = C.FOOT_RADIUS
        weight = np.full((n, C.NUM_LEGS), C.TOTAL_MASS * C.GRAVITY / C.NUM_LEGS)
        sensors = SensorData(
            gyro=self.omega.copy(), accelerometer=np.tile([0.0, 0.0, C.GRAVITY], (n, 1)),
            q=self.q.copy(), q_dot=self.q_dot.copy(), tau=self._torque(), foot_force=weight)
        truth = GroundTruth(
            base_position=self.base.copy(), base_quaternion=quaternion,
            base_linear_velocity=self.velocity.copy(),
            base_linear_velocity_body=np.einsum("nji,nj->ni", rot, self.velocity),
            base_angular_velocity=self.omega.copy(), gravity_body=np.tile([0.0, 0.0, 1.0], (n, 1)),
            base_height=self.base[:, 2].copy(), foot_position=feet, foot_ground_height=np.zeros((n, C.NUM_LEGS)),
            foot_velocity=np.repeat(self.velocity[:, None, :], C.NUM_LEGS, axis=1), foot_contact=weight > 0,
            qpos=np.concatenate([self.base, quaternion, self.q], axis=1),
            qvel=np.concatenate([self.velocity, self.omega, self.q_dot], axis=1),
            fallen=self.base[:, 2] < C.FALL_MIN_BASE_HEIGHT, time=self.time.copy())
        return sensors, truth


def standing_state(k: int):
    """A valid RobotState of a robot standing at tick k: what the scheduler, the selector and
    π_L expect from the estimator."""
    import numpy as np
    from lta_msgs.msg import RobotState

    from lta_core import constants
    from lta_core.ros import conversions

    msg = RobotState(base_height=constants.NOMINAL_BASE_HEIGHT, valid=True)
    msg.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
    msg.gravity_body = np.array([0.0, 0.0, 1.0])
    msg.q = constants.NOMINAL_Q.astype(float)
    msg.contact = [True] * 4
    return msg


def clock(k: int):
    """The bridge's /clock offering tick k: every tick-driven node takes only that tick, or the
    one after it (``lta_core.ticks``)."""
    from rosgraph_msgs.msg import Clock

    from lta_core import constants
    from lta_core.ros import conversions

    return Clock(clock=conversions.stamp(k * constants.CONTROL_DT))


def offer(executor, clock_publisher, k: int, *nodes) -> None:
    """Publish /clock at tick k and spin until each of ``nodes`` has heard it."""
    from lta_core.ros import conversions

    msg = clock(k)
    clock_publisher.publish(msg)
    spin_until(executor, lambda: all(n.ticks.core.clock.offered == conversions.nanoseconds(msg.clock) for n in nodes))


def wait_until(predicate: Callable[[], object], timeout: float = 10.0, period: float = 0.01) -> bool:
    """Poll ``predicate()`` every ``period`` s until it is true (True) or ``timeout`` s pass
    (False): for what another process does, where no executor is spun."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(period)
    return True


@contextmanager
def in_process(*node_factories: Callable) -> Iterator[tuple]:
    """rclpy.init, the given nodes plus a 'probe' node on one executor; yields (executor, probe, *nodes)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    nodes = [make() for make in node_factories]
    probe = rclpy.create_node("probe")
    executor = SingleThreadedExecutor()
    for node in (*nodes, probe):
        executor.add_node(node)
    try:
        yield (executor, probe, *nodes)
    finally:
        for node in (*nodes, probe):
            node.destroy_node()
        rclpy.try_shutdown()


def spin_until(executor, predicate: Callable[[], object], max_spins: int = 2000) -> None:
    """Spin until ``predicate()`` is true; fail after ``max_spins`` 10 ms spins."""
    for _ in range(max_spins):
        if predicate():
            return
        executor.spin_once(timeout_sec=0.01)
    raise AssertionError("condition not met while spinning")


def spin_for(executor, spins: int) -> None:
    for _ in range(spins):
        executor.spin_once(timeout_sec=0.01)


def wait_for_subscribers(executor, *publishers) -> None:
    """Spin until every publisher is matched with at least one subscription (DDS discovery)."""
    spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in publishers))


def wire(executor, probe, qos, listen: tuple, *publish: tuple) -> tuple:
    """The probe's side of a node test: subscribe to ``listen`` = (type, topic) and create a
    publisher per (type, topic) of ``publish``, matched with the node's subscriptions.

    Returns (the list the received messages are appended to, *publishers).
    """
    received: list = []
    probe.create_subscription(*listen, received.append, qos)
    publishers = [probe.create_publisher(msg_type, topic, qos) for msg_type, topic in publish]
    wait_for_subscribers(executor, *publishers)
    return (received, *publishers)
