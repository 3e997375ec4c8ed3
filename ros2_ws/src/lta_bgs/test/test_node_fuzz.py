"""The scheduler node fed random and adversarial messages on every topic it reads: no handler
raises, and every GaitReference it publishes is finite, with known gaits and commands in limits."""

from __future__ import annotations

from functools import partial
from operator import attrgetter

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from lta_msgs.msg import GaitCommand, GaitReference  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_bgs.gaits import NUM_GAITS, TROT  # noqa: E402
from lta_bgs.node import GaitSchedulerNode  # noqa: E402
from lta_bgs.scheduler import BGSParams  # noqa: E402
from lta_core.ros.fuzzing import Captured, gait_commands, robot_states, stamps  # noqa: E402
from lta_core.ros.testing import clock, in_process, standing_state  # noqa: E402

JOINED = partial(GaitSchedulerNode, cli_args=["--ros-args", "-p", "wait_for_gait_command:=true"])


@pytest.fixture(scope="module")
def schedulers():
    with in_process(GaitSchedulerNode, JOINED, JOINED) as (_, _, *built):
        for node in built:
            node.pub = Captured()
        yield built


def assert_reference_ok(msg: GaitReference) -> None:
    numbers = [*msg.foot_x_ref, *msg.foot_y_ref, *msg.foot_z_ref, *msg.phase, msg.transition_progress,
               msg.omega_stab, *msg.velocity_command]
    assert np.isfinite(numbers).all()
    assert 0 <= msg.gait < NUM_GAITS and 0 <= msg.target_gait < NUM_GAITS
    assert np.all(np.abs(msg.velocity_command) <= np.array(BGSParams().max_command))
    assert all(0.0 <= p < 1.0 for p in msg.phase) and 0.0 <= msg.transition_progress <= 1.0


@settings(max_examples=150, deadline=None)
@given(events=st.lists(st.one_of(
    st.tuples(st.just("on_state"), robot_states()), st.tuples(st.just("on_gait"), gait_commands()),
    st.tuples(st.just("ticks.on_clock"), st.builds(Clock, clock=stamps()))), max_size=12))
def test_the_scheduler_survives_any_messages_and_publishes_only_valid_references(schedulers, events):
    for bgs in schedulers[:2]:
        bgs.pub.clear()
        for handler, msg in events:
            attrgetter(handler)(bgs)(msg)
        for out in bgs.pub:
            assert_reference_ok(out)


def test_a_non_finite_state_and_command_still_complete_the_tick(schedulers):
    """In lockstep a dropped tick stalls the chain: bad numbers are replaced, the tick answered."""
    bgs = schedulers[2]  # untouched by the fuzzing
    state = standing_state(0)
    state.v_body = [float("nan"), 0.0, 0.0]
    gait = GaitCommand(gait=TROT, velocity_command=[float("inf"), 0.0, 0.0])
    gait.header.stamp = state.header.stamp
    bgs.ticks.on_clock(clock(0))
    bgs.on_state(state)
    bgs.on_gait(gait)
    assert len(bgs.pub) == 1 and bgs.pub[0].target_gait == TROT
    assert_reference_ok(bgs.pub[0])
