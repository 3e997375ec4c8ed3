"""Checks of the messages a node subscribes to, and the throttled log line that reports them.

Pure functions over message fields (duck-typed, no ROS import). Each ``*_problem`` returns None
when the node may use the message, else a ``Problem`` naming the cause; the node then drops the
message, answers its tick with a safe value, or (JointCommand) clips it, and logs through
``RejectLog``. The gait-specific checks (gait ids, GaitCommand, ScriptCommand, GaitReference)
live in ``lta_bgs.validation``, next to the gait table. Why each topic is checked where it is:
docs/reliability.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from lta_core import constants

# JointCommand gains above ten times the trained ones are a foreign controller's mistake, and
# MuJoCo's PD (Kp q* - Kp q) loses every digit to cancellation long before the gains overflow.
MAX_KP = 10 * constants.KP
MAX_KD = 10 * constants.KD


@dataclass(frozen=True)
class Problem:
    """What is wrong with a message: ``cause`` (fixed words, what log lines are throttled by) and
    ``detail`` (the values at fault)."""

    cause: str
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.cause} ({self.detail})" if self.detail else self.cause


def stamp_problem(stamp) -> Problem | None:
    """builtin_interfaces/Time must be a time of the simulation: sec >= 0, nanosec < 1e9."""
    if stamp.sec < 0:
        return Problem("negative stamp", f"sec = {stamp.sec}")
    if stamp.nanosec >= 10**9:
        return Problem("malformed stamp", f"nanosec = {stamp.nanosec} >= 1e9")
    return None


def non_finite_problem(**fields) -> Problem | None:
    """A Problem naming the fields (name=values) that hold NaN or inf."""
    bad = [name for name, values in fields.items() if not np.isfinite(np.asarray(values, dtype=float)).all()]
    return Problem("NaN or inf", ", ".join(bad)) if bad else None


def twist_problem(msg) -> Problem | None:
    """/cmd_vel: only v_x, v_y and ω_z drive the robot; they must be finite."""
    return non_finite_problem(**{"linear.x": msg.linear.x, "linear.y": msg.linear.y,
                                 "angular.z": msg.angular.z})


@dataclass(frozen=True)
class JointTargets:
    """What a JointCommand asks of the joints: targets q* (12,) [rad] and the PD gains."""

    position: np.ndarray
    kp: float
    kd: float


def read_joint_command(msg) -> tuple[JointTargets | None, list[Problem]]:
    """A JointCommand as the bridge applies it, and what was wrong with it (docs/backend.md).

    Refused, (None, [problem]): a bad stamp (no tick to match), not 12 targets (no joint order to
    map), NaN or inf (no nearest value). Clipped, (targets, [a problem per clipped cause]):
    targets beyond the URDF joint limits to the limits, gains to [0, MAX_KP] and [0, MAX_KD]; a
    refusal would leave a lockstep tick unanswered, while the nearest valid command answers it.
    """
    if problem := stamp_problem(msg.header.stamp):
        return None, [problem]
    if len(msg.position) != constants.NUM_JOINTS:
        return None, [Problem("wrong number of joint targets", f"{len(msg.position)}, expected {constants.NUM_JOINTS}")]
    if problem := non_finite_problem(position=msg.position, kp=msg.kp, kd=msg.kd):
        return None, [problem]
    problems = []
    position = np.asarray(msg.position, dtype=float)
    if len(beyond := np.flatnonzero((position < constants.JOINT_LOWER) | (position > constants.JOINT_UPPER))):
        problems.append(Problem("joint target beyond its limits",
                                ", ".join(constants.JOINT_NAMES[j] for j in beyond)))
    gains, faults = {}, []
    for name, gain, highest in (("kp", msg.kp, MAX_KP), ("kd", msg.kd, MAX_KD)):
        gains[name] = min(max(gain, 0.0), highest)
        if gains[name] != gain:
            faults.append(f"{name} = {gain:g}, valid 0..{highest:g}")
    if faults:
        problems.append(Problem("gain out of range", "; ".join(faults)))
    return JointTargets(np.clip(position, constants.JOINT_LOWER, constants.JOINT_UPPER), **gains), problems


def joint_command_problem(msg) -> Problem | None:
    """None when the bridge applies ``msg`` as sent (what a controller must publish), else the
    first thing it refuses or clips."""
    return next(iter(read_joint_command(msg)[1]), None)


def robot_state_problem(msg) -> Problem | None:
    """RobotState: every number finite. Nothing narrower: the estimator's own estimate may leave
    any band (its height goes negative in a fall) and training gave π_L the same; ``valid`` is the
    estimator's word on whether π_L may act on it (lta_policies.stand_hold)."""
    o = msg.orientation
    return non_finite_problem(
        gravity_body=msg.gravity_body, q=msg.q, omega_body=msg.omega_body, q_dot=msg.q_dot,
        v_body=msg.v_body, base_height=msg.base_height, tau=msg.tau, orientation=[o.w, o.x, o.y, o.z])


class RejectLog:
    """One warning per (topic, cause) and ``period_s``: the first rejection is logged at once;
    repeats within the period are counted and their number joins the next line of that cause.

    rclpy's own ``throttle_duration_sec`` throttles per call site, so one cause flooding a topic
    would hide every other; here each cause keeps its own line.
    """

    def __init__(self, warn: Callable[[str], None], period_s: float = 1.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.warn, self.period_s, self.clock = warn, period_s, clock
        self.last: dict[tuple[str, str], float] = {}
        self.suppressed: dict[tuple[str, str], int] = {}

    def __call__(self, topic: str, problem: Problem, action: str, source: Callable[[], str] | None = None,
                 verb: str = "rejected") -> None:
        """Report that a message on ``topic`` had ``problem`` and what the node did instead;
        ``source()`` (a graph query, so only called for a line that is logged) names its sender;
        ``verb`` starts the line ("clipped" for a message used after repair)."""
        key = (topic, problem.cause)
        now = self.clock()
        if now - self.last.get(key, -math.inf) < self.period_s:
            self.suppressed[key] = self.suppressed.get(key, 0) + 1
            return
        self.last[key] = now
        repeats = self.suppressed.pop(key, 0)
        more = f" [{repeats} more since the last report]" if repeats else ""
        sender = f" ({source()})" if source else ""
        self.warn(f"{verb} {topic}{sender}: {problem}; {action}{more}")
