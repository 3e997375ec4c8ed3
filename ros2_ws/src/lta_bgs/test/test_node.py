"""The scheduler node turns RobotState and GaitCommand into the core's GaitReference."""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from lta_msgs.msg import GaitCommand, GaitReference, RobotState  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_bgs.gaits import DUTY, TROT  # noqa: E402
from lta_bgs.node import RELIABLE, GaitSchedulerNode  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.testing import in_process, offer, spin_for, spin_until, wire  # noqa: E402


def test_trot_request_gives_the_trot_schedule_and_bad_ids_are_rejected():
    with in_process(GaitSchedulerNode) as (executor, probe, bgs):
        check_node(executor, probe, bgs)


def check_node(executor, probe, bgs):
    refs, pub_state, pub_gait, pub_clock = wire(
        executor, probe, RELIABLE, (GaitReference, "/lta/gait_reference"),
        (RobotState, "/lta/robot_state"), (GaitCommand, "/lta/gait_command"), (Clock, "/clock"))
    # The command comes with the gait; beyond max_command (2.5, 0.5, 1.0) it is clamped.
    pub_gait.publish(GaitCommand(gait=TROT, source=GaitCommand.SOURCE_OVERRIDE, velocity_command=[0.5, 0.9, 0.0]))
    spin_until(executor, lambda: bgs.gait_request == TROT and bgs.v_cmd[0] == 0.5)
    ticks = 200
    for k in range(ticks):
        state = RobotState(base_height=constants.NOMINAL_BASE_HEIGHT, valid=True)
        state.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
        offer(executor, pub_clock, k, bgs)
        pub_state.publish(state)
        spin_until(executor, lambda: len(refs) > k)
    assert refs[-1].gait == TROT and not refs[-1].in_transition
    np.testing.assert_array_equal(refs[-1].velocity_command, [0.5, 0.5, 0.0])   # what π_L is told
    assert conversions.seconds(refs[-1].header.stamp) == pytest.approx((ticks - 1) * constants.CONTROL_DT)
    contact = np.array([r.contact_ref for r in refs[-100:]], dtype=float)  # 1 s = 2.5 trot cycles
    assert np.allclose(contact[:80].mean(axis=0), DUTY[TROT], atol=0.02)
    assert np.array_equal(contact[:, 0], contact[:, 3]) and np.array_equal(contact[:, 1], contact[:, 2])

    pub_gait.publish(GaitCommand(gait=42))
    spin_for(executor, 20)
    assert bgs.gait_request == TROT  # unknown id 42 rejected, trot kept
    pub_gait.publish(GaitCommand(gait=GaitCommand.AUTO))
    spin_for(executor, 20)
    assert bgs.gait_request == TROT  # AUTO is the selector's business


def test_backward_commands_are_held_to_the_max_backward_parameter():
    from rclpy.parameter import Parameter

    from lta_core.ros.node_runtime import NodeConfigError

    limited = lambda: GaitSchedulerNode(parameter_overrides=[Parameter("max_backward", value=0.2)])  # noqa: E731
    with in_process(limited) as (executor, probe, bgs):
        refs, pub_state, pub_gait, pub_clock = wire(
            executor, probe, RELIABLE, (GaitReference, "/lta/gait_reference"),
            (RobotState, "/lta/robot_state"), (GaitCommand, "/lta/gait_command"), (Clock, "/clock"))
        pub_gait.publish(GaitCommand(gait=TROT, source=GaitCommand.SOURCE_OVERRIDE, velocity_command=[-0.5, 0.0, 0.0]))
        spin_until(executor, lambda: bgs.gait_request == TROT and bgs.v_cmd[0] == -0.5)
        state = RobotState(base_height=constants.NOMINAL_BASE_HEIGHT, valid=True)
        offer(executor, pub_clock, 0, bgs)
        pub_state.publish(state)
        spin_until(executor, lambda: len(refs) > 0)
        assert refs[-1].velocity_command[0] == pytest.approx(-0.2)   # what π_L is told
    rclpy.init()
    try:
        with pytest.raises(NodeConfigError, match="max_backward must be a non-negative speed"):
            GaitSchedulerNode(parameter_overrides=[Parameter("max_backward", value=-1.0)])
        with pytest.raises(NodeConfigError, match="stance_feet must be one of base, ground"):
            GaitSchedulerNode(parameter_overrides=[Parameter("stance_feet", value="world")])
        node = GaitSchedulerNode(parameter_overrides=[Parameter("stance_feet", value="ground")])
        assert node.scheduler.params.stance_feet == "ground"
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
