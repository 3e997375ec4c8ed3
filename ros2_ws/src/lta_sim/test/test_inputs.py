"""The checks of subscribed messages and their throttled log line; the bridge fed fuzzed commands."""

from __future__ import annotations

import math
from functools import partial

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from lta_msgs.msg import JointCommand, RobotState  # noqa: E402

from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.fuzzing import joint_commands, script_commands  # noqa: E402
from lta_core.inputs import (  # noqa: E402
    MAX_KD, MAX_KP, Problem, RejectLog, joint_command_problem, read_joint_command, robot_state_problem, stamp_problem)
from lta_core.ros.testing import in_process  # noqa: E402


def valid_command(**changes) -> JointCommand:
    msg = conversions.joint_command_msg(constants.NOMINAL_Q, constants.KP, constants.KD, 0.01)
    for name, value in changes.items():
        setattr(msg, name, value)
    return msg


def test_stamps_must_be_times_of_the_simulation():
    assert stamp_problem(Time(sec=3, nanosec=999_999_999)) is None
    assert stamp_problem(Time(sec=-1, nanosec=0)).cause == "negative stamp"
    assert stamp_problem(Time(sec=0, nanosec=10**9)).cause == "malformed stamp"


@pytest.mark.parametrize("changes, cause", [
    ({}, None),
    ({"position": [0.0] * 11}, "wrong number of joint targets"),
    ({"position": list(constants.NOMINAL_Q[:11]) + [math.nan]}, "NaN or inf"),
    ({"kd": math.inf}, "NaN or inf"),
    ({"position": list(constants.NOMINAL_Q[:11]) + [constants.JOINT_UPPER[11] + 1e-9]},
     "joint target beyond its limits"),
    ({"kp": MAX_KP + 1.0}, "gain out of range"),
    ({"kd": -0.1}, "gain out of range"),
])
def test_joint_commands_need_twelve_finite_targets_within_limits_and_sane_gains(changes, cause):
    problem = joint_command_problem(valid_command(**changes))
    assert (problem and problem.cause) == cause


def test_the_bridge_clips_targets_and_gains_and_refuses_what_has_no_nearest_value():
    position = constants.NOMINAL_Q.copy()
    position[2], position[4] = -9.0, 9.0
    targets, problems = read_joint_command(valid_command(position=list(position), kp=1e6, kd=-1.0))
    expected = constants.NOMINAL_Q.copy()
    expected[2], expected[4] = constants.JOINT_LOWER[2], constants.JOINT_UPPER[4]
    np.testing.assert_array_equal(targets.position, expected)
    assert (targets.kp, targets.kd) == (MAX_KP, 0.0)
    assert [str(p) for p in problems] == [
        "joint target beyond its limits (FL_calf, FR_thigh)",
        f"gain out of range (kp = 1e+06, valid 0..{MAX_KP:g}; kd = -1, valid 0..{MAX_KD:g})"]
    targets, problems = read_joint_command(valid_command())  # valid: applied as sent
    assert problems == [] and (targets.kp, targets.kd) == (constants.KP, constants.KD)
    np.testing.assert_array_equal(targets.position, constants.NOMINAL_Q)
    negative = valid_command()
    negative.header.stamp = Time(sec=-1, nanosec=0)
    for msg, cause in ((valid_command(position=[0.0] * 13), "wrong number of joint targets"),
                       (valid_command(kp=math.nan), "NaN or inf"), (negative, "negative stamp")):
        targets, problems = read_joint_command(msg)
        assert targets is None and [p.cause for p in problems] == [cause]


def test_a_problem_names_the_fields_and_joints_at_fault():
    problem = joint_command_problem(valid_command(position=[*constants.JOINT_LOWER[:-1], -9.0]))
    assert str(problem) == f"joint target beyond its limits ({constants.JOINT_NAMES[-1]})"
    state = RobotState(v_body=[0.0, math.nan, 0.0], base_height=math.inf)
    assert str(robot_state_problem(state)) == "NaN or inf (v_body, base_height)"


def test_reject_log_writes_one_line_per_cause_and_period_and_counts_the_rest():
    lines, now = [], [0.0]
    log = RejectLog(lines.append, period_s=1.0, clock=lambda: now[0])
    for _ in range(5):
        log("/a", Problem("NaN or inf", "x"), "dropped")
    log("/a", Problem("negative stamp"), "dropped")  # another cause: not hidden by the flood
    log("/b", Problem("NaN or inf", "x"), "dropped")  # another topic
    now[0] = 1.5
    log("/a", Problem("NaN or inf", "y"), "dropped")
    assert lines == ["rejected /a: NaN or inf (x); dropped", "rejected /a: negative stamp; dropped",
                     "rejected /b: NaN or inf (x); dropped",
                     "rejected /a: NaN or inf (y); dropped [4 more since the last report]"]


def test_the_sender_is_named_and_looked_up_only_for_a_line_that_is_logged():
    lines, lookups = [], []

    def sender() -> str:
        lookups.append(1)
        return "published by /rogue"

    log = RejectLog(lines.append, period_s=1.0, clock=lambda: 0.0)
    for _ in range(3):
        log("/a", Problem("ahead of the bridge's clock", "stamp 1e6 s"), "dropped", source=sender)
    assert lines == ["rejected /a (published by /rogue): ahead of the bridge's clock (stamp 1e6 s); dropped"]
    assert len(lookups) == 1


@pytest.fixture(scope="module")
def bridge():
    from lta_sim.bridge_node import BridgeNode

    # speed 0: a valid command for the offered tick steps the simulation at once, no timer needed.
    with in_process(partial(BridgeNode, cli_args=["--ros-args", "-p", "speed:=0.0"])) as (_, _, node):
        yield node


@settings(max_examples=150, deadline=None)
@given(command=joint_commands(), answer_the_tick=st.booleans())
def test_the_bridge_applies_usable_commands_clipped_and_stays_finite(bridge, command, answer_the_tick):
    core = bridge.core
    if answer_the_tick:  # the stamp of the offered tick, so that a usable command steps the simulation
        command.header.stamp = conversions.stamp(core.sim_time)
    on_tick = abs(conversions.seconds(command.header.stamp) - core.sim_time) < 0.5 * constants.CONTROL_DT
    ticks = core.ticks
    usable = read_joint_command(command)[0] is not None
    bridge.on_command(command)
    assert core.ticks == ticks + (on_tick and usable)
    if core.command is not None:
        _, targets = core.command
        assert np.all((targets.position >= constants.JOINT_LOWER) & (targets.position <= constants.JOINT_UPPER))
        assert 0.0 <= targets.kp <= MAX_KP and 0.0 <= targets.kd <= MAX_KD
    for field in ("q", "q_dot", "tau", "gyro", "accelerometer", "foot_force"):
        assert np.isfinite(getattr(core.sensor, field)).all(), field


@settings(max_examples=50, deadline=None)
@given(announced=script_commands())
def test_the_bridge_reads_only_well_formed_script_stamps(bridge, announced):
    before = bridge.core.announced_until
    bridge.on_announced(announced)
    if stamp_problem(announced.header.stamp):
        assert bridge.core.announced_until == before
    else:
        assert bridge.core.announced_until == max(before, conversions.seconds(announced.header.stamp))
