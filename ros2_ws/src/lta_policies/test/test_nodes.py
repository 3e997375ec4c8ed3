"""The gait-selector and π_L nodes, run in-process."""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from lta_msgs.msg import GaitCommand, GaitReference, JointCommand, RobotState  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_bgs.gaits import BOUND, RUN, STAND, TROT  # noqa: E402
from lta_policies.commands import froude_gait  # noqa: E402
from lta_policies.gait_selector_node import GaitSelectorNode  # noqa: E402
from lta_policies.locomotion_node import RELIABLE, LocomotionPolicyNode  # noqa: E402
from lta_policies.testing import hide_shipped_gait_policy  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.node_runtime import NodeConfigError  # noqa: E402
from lta_core.ros.testing import in_process, offer, spin_for, spin_until, standing_state, wire  # noqa: E402


def test_froude_rule_stands_trots_and_runs():
    assert froude_gait(np.zeros(3)) == STAND
    assert froude_gait(np.array([0.5, 0.0, 0.0])) == TROT
    assert froude_gait(np.array([1.5, 0.0, 0.0])) == RUN
    assert froude_gait(np.array([0.0, 0.0, 0.5])) == TROT  # turning on the spot is not standing


def test_override_wins_and_auto_releases_it():
    with in_process(GaitSelectorNode) as (executor, probe, selector):
        got, pub_state, pub_override, pub_cmd, pub_clock = wire(
            executor, probe, RELIABLE, (GaitCommand, "/lta/gait_command"), (RobotState, "/lta/robot_state"),
            (GaitCommand, "/lta/gait_override"), (Twist, "/cmd_vel"), (Clock, "/clock"))
        pub_cmd.publish(conversions.twist_msg(0.5, 0.0, 0.0))
        spin_until(executor, lambda: selector.command.latest[0] == 0.5)
        for k, override in enumerate([None, BOUND, None, GaitCommand.AUTO]):
            if override is not None:
                pub_override.publish(GaitCommand(gait=override))
                held = None if override == GaitCommand.AUTO else override
                spin_until(executor, lambda: selector.override == held)
            offer(executor, pub_clock, k, selector)
            pub_state.publish(standing_state(k))
            spin_until(executor, lambda: len(got) > k)
        assert [g.gait for g in got] == [TROT, BOUND, BOUND, TROT]
        assert got[1].source == GaitCommand.SOURCE_OVERRIDE and got[3].source == GaitCommand.SOURCE_RULE


def test_learned_selector_refuses_without_a_checkpoint(tmp_path, monkeypatch):
    hide_shipped_gait_policy(monkeypatch, tmp_path)
    rclpy.init(args=["--ros-args", "-p", "selector:=learned"])
    try:
        with pytest.raises(NodeConfigError, match="no trained π_G|none exists"):
            GaitSelectorNode()
    finally:
        rclpy.try_shutdown()


def test_policy_answers_each_tick_once_both_inputs_arrived_in_either_order():
    with in_process(LocomotionPolicyNode) as (executor, probe, policy):
        commands, pub_state, pub_ref, pub_clock = wire(
            executor, probe, RELIABLE, (JointCommand, "/lta/joint_command"), (RobotState, "/lta/robot_state"),
            (GaitReference, "/lta/gait_reference"), (Clock, "/clock"))
        for k in range(4):
            offer(executor, pub_clock, k, policy)
            ref = GaitReference(contact_ref=[True] * 4)
            ref.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
            first, second = ((pub_state, standing_state(k)), (pub_ref, ref)) if k % 2 else ((pub_ref, ref), (pub_state, standing_state(k)))
            first[0].publish(first[1])
            spin_for(executor, 5)
            assert len(commands) == k  # half a tick: no answer yet
            second[0].publish(second[1])
            spin_until(executor, lambda: len(commands) > k)
        stamps = [conversions.seconds(c.header.stamp) for c in commands]
        assert stamps == pytest.approx([k * constants.CONTROL_DT for k in range(4)])
        assert all(len(c.position) == 12 and np.all(np.isfinite(c.position)) for c in commands)
        pub_ref.publish(ref)  # a re-offered tick is answered again, with the same command
        spin_until(executor, lambda: len(commands) > 4)
        assert list(commands[4].position) == list(commands[3].position)


def test_selector_rejects_bad_commands_and_times_out_to_zero(monkeypatch):
    from lta_core.ros.conversions import VelocityCommand

    monkeypatch.setattr(VelocityCommand, "TWIST_TIMEOUT_S", 0.2)
    with in_process(GaitSelectorNode) as (executor, probe, selector):
        got, pub_state, pub_cmd, pub_override, pub_clock = wire(
            executor, probe, RELIABLE, (GaitCommand, "/lta/gait_command"), (RobotState, "/lta/robot_state"),
            (Twist, "/cmd_vel"), (GaitCommand, "/lta/gait_override"), (Clock, "/clock"))
        pub_cmd.publish(conversions.twist_msg(0.5, 0.0, 0.0))
        pub_cmd.publish(conversions.twist_msg(float("nan"), 0.0, 0.0))  # rejected: 0.5 holds
        pub_override.publish(GaitCommand(gait=42))  # rejected: no override
        spin_until(executor, lambda: selector.command.latest[0] == 0.5)
        offer(executor, pub_clock, 0, selector)
        pub_state.publish(standing_state(0))
        spin_until(executor, lambda: len(got) > 0)
        assert got[0].gait == TROT and list(got[0].velocity_command) == [0.5, 0.0, 0.0]
        import time

        time.sleep(0.3)                            # no /cmd_vel for longer than the timeout
        offer(executor, pub_clock, 1, selector)
        pub_state.publish(standing_state(1))
        spin_until(executor, lambda: len(got) > 1)
        assert got[1].gait == STAND and list(got[1].velocity_command) == [0.0, 0.0, 0.0]


def test_a_lost_estimate_makes_the_stack_hold_stand():
    """Selector: stand wins over the rule and an override. π_L: the nominal stand pose, stiff."""
    def state(k: int, valid: bool) -> RobotState:
        msg = standing_state(k)
        msg.valid = valid
        return msg

    pattern = [False, True, True, False, False, True]   # no finite sample yet, walking, lost, back
    with in_process(GaitSelectorNode) as (executor, probe, selector):
        got, pub_state, pub_override, pub_cmd, pub_clock = wire(
            executor, probe, RELIABLE, (GaitCommand, "/lta/gait_command"), (RobotState, "/lta/robot_state"),
            (GaitCommand, "/lta/gait_override"), (Twist, "/cmd_vel"), (Clock, "/clock"))
        pub_cmd.publish(conversions.twist_msg(0.5, 0.0, 0.0))
        pub_override.publish(GaitCommand(gait=BOUND))
        spin_until(executor, lambda: selector.command.latest[0] == 0.5 and selector.override == BOUND)
        for k, valid in enumerate(pattern):
            offer(executor, pub_clock, k, selector)
            pub_state.publish(state(k, valid))
            spin_until(executor, lambda: len(got) > k)
        assert [g.gait for g in got] == [STAND, BOUND, BOUND, STAND, STAND, BOUND]
    with in_process(LocomotionPolicyNode) as (executor, probe, policy):
        commands, pub_state, pub_ref, pub_clock = wire(
            executor, probe, RELIABLE, (JointCommand, "/lta/joint_command"), (RobotState, "/lta/robot_state"),
            (GaitReference, "/lta/gait_reference"), (Clock, "/clock"))
        for k, valid in enumerate(pattern):
            offer(executor, pub_clock, k, policy)
            ref = GaitReference(contact_ref=[True] * 4, velocity_command=[0.5, 0.0, 0.0])
            ref.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
            pub_ref.publish(ref)
            pub_state.publish(state(k, valid))
            spin_until(executor, lambda: len(commands) > k)
        held = [np.array_equal(c.position, constants.NOMINAL_Q) and c.kp == constants.KP
                for c in commands]
        assert held == [True, False, False, True, True, False]   # π_L's own action otherwise
