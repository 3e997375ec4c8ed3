"""Hypothesis strategies for the messages LTA's nodes subscribe to: random and adversarial.

For the fuzz tests of every node package (tests only: this module imports hypothesis). Numbers
mix plausible values with NaN, inf and extremes; stamps mix the ticks a run would send with any
``builtin_interfaces/Time`` the wire can carry (negative seconds, nanoseconds >= 1e9).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion, Twist
from hypothesis import strategies as st
from lta_msgs.msg import GaitCommand, GaitReference, JointCommand, RobotState, ScriptCommand, SensorState

from lta_core import constants
from lta_core.ros import conversions

EXTREMES = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0)
UINT8 = st.integers(0, 255)


def numbers() -> st.SearchStrategy[float]:
    return st.one_of(st.floats(-3.0, 3.0), st.sampled_from(EXTREMES), st.floats(allow_nan=True, allow_infinity=True))


def arrays(size: int) -> st.SearchStrategy[list[float]]:
    return st.lists(numbers(), min_size=size, max_size=size)


def stamps(ticks: int = 30) -> st.SearchStrategy[Time]:
    """Mostly ticks 0..ticks of a run, in any order; sometimes any Time at all."""
    tick = st.integers(0, ticks).map(lambda k: conversions.stamp(k * constants.CONTROL_DT))
    wire = st.builds(Time, sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))
    return st.one_of(tick, tick, wire)


def with_stamp(msg, stamp: Time):
    msg.header.stamp = stamp
    return msg


@st.composite
def twists(draw) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = draw(numbers()), draw(numbers()), draw(numbers())
    msg.angular.x, msg.angular.y, msg.angular.z = draw(numbers()), draw(numbers()), draw(numbers())
    return msg


@st.composite
def robot_states(draw) -> RobotState:
    w, x, y, z = draw(arrays(4))
    msg = RobotState(
        gravity_body=draw(arrays(3)), q=draw(arrays(12)), omega_body=draw(arrays(3)), q_dot=draw(arrays(12)),
        v_body=draw(arrays(3)), base_height=draw(numbers()), tau=draw(arrays(12)),
        contact=draw(st.lists(st.booleans(), min_size=4, max_size=4)),
        orientation=Quaternion(w=w, x=x, y=y, z=z), valid=draw(st.booleans()))
    return with_stamp(msg, draw(stamps()))


@st.composite
def sensor_states(draw) -> SensorState:
    msg = SensorState(gyro=draw(arrays(3)), accelerometer=draw(arrays(3)), q=draw(arrays(12)),
                      q_dot=draw(arrays(12)), tau=draw(arrays(12)), foot_force=draw(arrays(4)))
    return with_stamp(msg, draw(stamps()))


@st.composite
def gait_commands(draw) -> GaitCommand:
    msg = GaitCommand(gait=draw(UINT8), source=draw(UINT8), velocity_command=draw(arrays(3)))
    return with_stamp(msg, draw(stamps()))


@st.composite
def script_commands(draw) -> ScriptCommand:
    msg = ScriptCommand(velocity_command=draw(arrays(3)), gait=draw(UINT8))
    return with_stamp(msg, draw(stamps()))


@st.composite
def gait_references(draw) -> GaitReference:
    msg = GaitReference(
        contact_ref=draw(st.lists(st.booleans(), min_size=4, max_size=4)), foot_x_ref=draw(arrays(4)),
        foot_y_ref=draw(arrays(4)), foot_z_ref=draw(arrays(4)), phase=draw(arrays(4)), gait=draw(UINT8),
        target_gait=draw(UINT8), in_transition=draw(st.booleans()), transition_progress=draw(numbers()),
        omega_stab=draw(numbers()), velocity_command=draw(arrays(3)))
    return with_stamp(msg, draw(stamps()))


@st.composite
def joint_commands(draw) -> JointCommand:
    """Any length; often 12 targets inside the joint limits with sane gains, so some are valid."""
    if draw(st.booleans()):
        position = [draw(st.floats(lo, hi)) for lo, hi in zip(constants.JOINT_LOWER, constants.JOINT_UPPER)]
        kp, kd = draw(st.floats(0.0, 100.0)), draw(st.floats(0.0, 5.0))
    else:
        position = draw(st.lists(numbers(), max_size=20))
        kp, kd = draw(numbers()), draw(numbers())
    msg = JointCommand(position=position, kp=kp, kd=kd)
    return with_stamp(msg, draw(stamps()))


class Captured(list):
    """Stands in for a node's publisher in a fuzz test: ``publish`` appends."""

    def publish(self, msg) -> None:
        self.append(msg)
