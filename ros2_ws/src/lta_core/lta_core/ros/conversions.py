"""Arrays <-> lta_msgs at the edge of the nodes. Only nodes import this module.

Every function converts robot ``i`` of a batched ``SensorData`` / ``GroundTruth`` (N, ...) to a
message, or a message to a batch of one.
"""

from __future__ import annotations

import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Twist
from lta_msgs.msg import GaitCommand, JointCommand, SensorState, SimGroundTruth
from sensor_msgs.msg import Imu, JointState

from lta_core import constants
from lta_core.inputs import Problem, twist_problem
from lta_core.state import GroundTruth, SensorData


def stamp(seconds: float) -> Time:
    ns = int(round(seconds * 1e9))
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def nanoseconds(time_msg: Time) -> int:
    """A stamp as one exact integer, the key of a tick (``stamp(t)`` rounds t to the nanosecond)."""
    return time_msg.sec * 10**9 + time_msg.nanosec


def seconds(time_msg: Time) -> float:
    return time_msg.sec + time_msg.nanosec * 1e-9


def twist_msg(vx: float, vy: float, wz: float) -> Twist:
    """A /cmd_vel command: v_x, v_y [m/s] and yaw rate [rad/s] in the base frame."""
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = float(vx), float(vy), float(wz)
    return msg


def sensor_state_msg(sensor: SensorData, t: float, i: int = 0) -> SensorState:
    msg = SensorState()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = "base"
    msg.gyro = sensor.gyro[i].astype(float)
    msg.accelerometer = sensor.accelerometer[i].astype(float)
    msg.q = sensor.q[i].astype(float)
    msg.q_dot = sensor.q_dot[i].astype(float)
    msg.tau = sensor.tau[i].astype(float)
    msg.foot_force = sensor.foot_force[i].astype(float)
    return msg


def sensor_data(msg: SensorState) -> SensorData:
    """A batch of one from a SensorState message."""
    return SensorData(
        gyro=np.asarray(msg.gyro, dtype=float)[None],
        accelerometer=np.asarray(msg.accelerometer, dtype=float)[None],
        q=np.asarray(msg.q, dtype=float)[None],
        q_dot=np.asarray(msg.q_dot, dtype=float)[None],
        tau=np.asarray(msg.tau, dtype=float)[None],
        foot_force=np.asarray(msg.foot_force, dtype=float)[None],
    )


def imu_msg(sensor: SensorData, t: float, i: int = 0) -> Imu:
    """sensor_msgs/Imu for standard tools; orientation unknown (covariance[0] = -1 per REP 145)."""
    msg = Imu()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = "imu"
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = map(float, sensor.gyro[i])
    acc = msg.linear_acceleration
    acc.x, acc.y, acc.z = map(float, sensor.accelerometer[i])
    return msg


def joint_state_msg(sensor: SensorData, t: float, i: int = 0) -> JointState:
    msg = JointState()
    msg.header.stamp = stamp(t)
    msg.name = list(constants.JOINT_NAMES)
    msg.position = sensor.q[i].astype(float).tolist()
    msg.velocity = sensor.q_dot[i].astype(float).tolist()
    msg.effort = sensor.tau[i].astype(float).tolist()
    return msg


def ground_truth_msg(truth: GroundTruth, t: float, terrain: str, episode: int, i: int = 0) -> SimGroundTruth:
    msg = SimGroundTruth()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = "world"
    pose = msg.base_pose
    pose.position.x, pose.position.y, pose.position.z = map(float, truth.base_position[i])
    w, x, y, z = map(float, truth.base_quaternion[i])
    pose.orientation = Quaternion(w=w, x=x, y=y, z=z)
    twist = msg.base_twist
    twist.linear.x, twist.linear.y, twist.linear.z = map(float, truth.base_linear_velocity[i])
    twist.angular.x, twist.angular.y, twist.angular.z = map(float, truth.base_angular_velocity[i])
    body = msg.base_linear_velocity_body
    body.x, body.y, body.z = map(float, truth.base_linear_velocity_body[i])
    msg.base_height = float(truth.base_height[i])
    msg.foot_position = truth.foot_position[i].reshape(-1).astype(float)
    msg.foot_contact = [bool(c) for c in truth.foot_contact[i]]
    msg.qpos = truth.qpos[i].astype(float).tolist()
    msg.qvel = truth.qvel[i].astype(float).tolist()
    msg.terrain = terrain
    msg.episode = episode
    msg.fallen = bool(truth.fallen[i])
    return msg


def joint_command_msg(position: np.ndarray, kp: float, kd: float, t: float) -> JointCommand:
    msg = JointCommand()
    msg.header.stamp = stamp(t)
    msg.position = np.asarray(position, dtype=float).tolist()
    msg.kp, msg.kd = float(kp), float(kd)
    return msg


class VelocityCommand:
    """The velocity command [v_x, v_y, ω_z] (and scripted gait) in force at a tick.

    Tools publish plain Twist on /cmd_vel. The command-script player also sends every tick's
    command ahead of time as an ``lta_msgs/ScriptCommand`` stamped with its tick, latched; while
    the script drives (``lta_core.ticks.CommandMode``) a tick that has one uses it, so in lockstep
    the command at each tick does not depend on message order or machine load. Otherwise the
    latest Twist holds.
    """

    # As ROS velocity controllers do: a Twist older than this no longer drives the robot.
    TWIST_TIMEOUT_S = 0.5

    def __init__(self, keep: int = 400) -> None:
        self.latest = np.zeros(3)
        self.latest_wall: float | None = None
        self.scripted: dict[int, tuple[np.ndarray, int]] = {}
        self.keep = keep

    def on_twist(self, msg) -> Problem | None:
        """Take a Twist, or leave everything as it was and say why not."""
        if problem := twist_problem(msg):
            return problem
        self.latest = np.array([msg.linear.x, msg.linear.y, msg.angular.z], dtype=float)
        self.latest_wall = time.monotonic()
        return None

    def twist_timed_out(self) -> bool:
        """A Twist came, then none for TWIST_TIMEOUT_S: the latest one no longer holds."""
        return self.latest_wall is not None and time.monotonic() - self.latest_wall > self.TWIST_TIMEOUT_S

    def on_script(self, stamp_msg: Time, v_cmd: np.ndarray, gait: int) -> None:
        """The command and gait of a ScriptCommand, as its node checked them, for its tick."""
        self.scripted[nanoseconds(stamp_msg)] = (v_cmd, gait)
        if len(self.scripted) > self.keep:
            # Only ticks of an earlier episode pile up, and they lie ahead of the new ones.
            self.scripted.pop(max(self.scripted))

    def forget_before(self, stamp_msg: Time) -> None:
        """Drop the scripted ticks before ``stamp_msg``, once it is answered: none is needed again
        (after a reset the player announces the new episode's ticks afresh)."""
        t = nanoseconds(stamp_msg)
        for old in [k for k in self.scripted if k < t]:
            del self.scripted[old]

    def has_script(self, stamp_msg: Time) -> bool:
        return nanoseconds(stamp_msg) in self.scripted

    def at(self, stamp_msg: Time, scripted: bool = True) -> tuple[np.ndarray, int]:
        """(v_cmd, scripted gait or GaitCommand.AUTO) for the tick ``stamp_msg``, from the script when
        ``scripted`` and it has the tick, else the latest Twist (zero after a Twist timeout)."""
        fallback = (self.current(), GaitCommand.AUTO)
        return self.scripted.get(nanoseconds(stamp_msg), fallback) if scripted else fallback

    def current(self) -> np.ndarray:
        """The latest Twist's command, or zero once it has timed out."""
        return np.zeros(3) if self.twist_timed_out() else self.latest
