"""The gait selector and π_L fed random and adversarial messages on every topic they read:
no handler raises, and everything they publish is finite and within its limits."""

from __future__ import annotations

import math
from functools import partial
from operator import attrgetter

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from lta_msgs.msg import GaitCommand, GaitReference, ScriptCommand  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_bgs.gaits import NUM_GAITS, TROT  # noqa: E402
from lta_policies.gait_selector_node import GaitSelectorNode  # noqa: E402
from lta_policies.locomotion_node import LocomotionPolicyNode  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.fuzzing import (  # noqa: E402
    Captured, gait_commands, gait_references, robot_states, script_commands, stamps, twists)
from lta_core.inputs import joint_command_problem  # noqa: E402
from lta_core.ros.testing import clock, in_process, standing_state  # noqa: E402

# The bridge's clock among the events: any stamp it might carry, a reset (going back) included.
CLOCKS = st.tuples(st.just("ticks.on_clock"), st.builds(Clock, clock=stamps()))


SCRIPT_SELECTOR = partial(GaitSelectorNode, cli_args=["--ros-args", "-p", "wait_for_command_script:=true"])
NODES = {"selector": GaitSelectorNode, "script_selector": SCRIPT_SELECTOR, "policy": LocomotionPolicyNode,
         # Untouched by the fuzzing, for the tests that need a known state:
         "fresh_script_selector": SCRIPT_SELECTOR, "fresh_policy": LocomotionPolicyNode}


@pytest.fixture(scope="module")
def nodes():
    with in_process(*NODES.values()) as (_, _, *built):
        for node in built:
            node.pub = Captured()
        yield dict(zip(NODES, built))


def assert_gait_command_ok(msg: GaitCommand) -> None:
    assert 0 <= msg.gait < NUM_GAITS
    assert msg.source in (GaitCommand.SOURCE_OVERRIDE, GaitCommand.SOURCE_RULE)
    assert np.isfinite(msg.velocity_command).all()


@settings(max_examples=150, deadline=None)
@given(events=st.lists(st.one_of(
    st.tuples(st.just("on_state"), robot_states()), st.tuples(st.just("on_cmd_vel"), twists()),
    st.tuples(st.just("on_script"), script_commands()), st.tuples(st.just("on_override"), gait_commands()),
    CLOCKS), max_size=12))
def test_the_selector_survives_any_messages_and_publishes_only_known_gaits(nodes, events):
    for selector in (nodes["selector"], nodes["script_selector"]):
        selector.pub.clear()
        for handler, msg in events:
            attrgetter(handler)(selector)(msg)
        for out in selector.pub:
            assert_gait_command_ok(out)


def test_a_scripted_gait_id_of_100_leaves_the_gait_to_the_rule(nodes):
    """The issue's crash: an IndexError that took the whole stack process down."""
    selector = nodes["fresh_script_selector"]  # waits for the script, as in the stack
    k = 3
    bad = ScriptCommand(velocity_command=[0.5, 0.0, 0.0], gait=100)
    bad.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
    selector.ticks.on_clock(clock(k))
    selector.on_state(standing_state(k))
    assert selector.pub == []  # waiting for the script's command of tick k
    selector.on_script(bad)
    assert [(g.gait, g.source, list(g.velocity_command)) for g in selector.pub] == [
        (TROT, GaitCommand.SOURCE_RULE, [0.5, 0.0, 0.0])]


def assert_joint_command_ok(msg) -> None:
    assert joint_command_problem(msg) is None
    assert (msg.kp, msg.kd) in ((constants.KP, constants.KD), (0.0, constants.DAMPING_KD))


@settings(max_examples=150, deadline=None)
@given(events=st.lists(st.one_of(
    st.tuples(st.just("on_state"), robot_states()), st.tuples(st.just("on_reference"), gait_references()),
    CLOCKS), max_size=12))
def test_the_policy_survives_any_messages_and_commands_only_valid_targets(nodes, events):
    policy = nodes["policy"]
    policy.pub.clear()
    for handler, msg in events:
        attrgetter(handler)(policy)(msg)
    for out in policy.pub:
        assert_joint_command_ok(out)


def test_the_policy_damps_a_tick_whose_inputs_are_not_finite(nodes):
    policy = nodes["fresh_policy"]
    for k, broken in enumerate(("state", "reference", None)):
        policy.ticks.on_clock(clock(k))
        ref = GaitReference(contact_ref=[True] * 4)
        ref.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
        state = standing_state(k)
        if broken == "state":
            state.v_body = [math.nan, 0.0, 0.0]
        elif broken == "reference":
            ref.foot_z_ref = [0.0, math.inf, 0.0, 0.0]
        policy.on_state(state)
        policy.on_reference(ref)
    assert [(c.kp, c.kd) for c in policy.pub] == [(0.0, constants.DAMPING_KD)] * 2 + [(constants.KP, constants.KD)]
