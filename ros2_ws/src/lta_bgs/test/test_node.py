"""The scheduler node turns RobotState, /cmd_vel and GaitCommand into the core's GaitReference."""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from lta_msgs.msg import GaitCommand, GaitReference, RobotState  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from lta_bgs.gaits import DUTY, TROT  # noqa: E402
from lta_bgs.node import RELIABLE, GaitSchedulerNode  # noqa: E402
from lta_sim import constants, conversions  # noqa: E402


@pytest.fixture
def nodes():
    rclpy.init()
    bgs, probe = GaitSchedulerNode(), rclpy.create_node("probe")
    executor = SingleThreadedExecutor()
    executor.add_node(bgs)
    executor.add_node(probe)
    yield bgs, probe, executor
    bgs.destroy_node()
    probe.destroy_node()
    rclpy.try_shutdown()


def spin_until(executor, predicate, limit=2000):
    for _ in range(limit):
        if predicate():
            return
        executor.spin_once(timeout_sec=0.01)
    raise AssertionError("timed out")


def test_trot_request_gives_the_trot_schedule_and_bad_ids_are_rejected(nodes):
    bgs, probe, executor = nodes
    refs: list[GaitReference] = []
    probe.create_subscription(GaitReference, "/lta/gait_reference", refs.append, RELIABLE)
    pub_state = probe.create_publisher(RobotState, "/lta/robot_state", RELIABLE)
    pub_gait = probe.create_publisher(GaitCommand, "/lta/gait_command", RELIABLE)
    pub_cmd = probe.create_publisher(Twist, "/cmd_vel", RELIABLE)
    spin_until(executor, lambda: pub_state.get_subscription_count() and pub_gait.get_subscription_count()
               and pub_cmd.get_subscription_count())
    cmd = Twist()
    cmd.linear.x = 0.5
    pub_cmd.publish(cmd)
    pub_gait.publish(GaitCommand(gait=TROT, source=GaitCommand.SOURCE_OVERRIDE))
    executor.spin_once(timeout_sec=0.1)
    executor.spin_once(timeout_sec=0.1)
    ticks = 200
    for k in range(ticks):
        state = RobotState(base_height=constants.NOMINAL_BASE_HEIGHT, valid=True)
        state.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
        pub_state.publish(state)
        spin_until(executor, lambda: len(refs) > k)
    assert refs[-1].gait == TROT and not refs[-1].in_transition
    assert conversions.seconds(refs[-1].header.stamp) == pytest.approx((ticks - 1) * constants.CONTROL_DT)
    contact = np.array([r.contact_ref for r in refs[-100:]], dtype=float)  # 1 s = 2.5 trot cycles
    assert np.allclose(contact[:80].mean(axis=0), DUTY[TROT], atol=0.02)
    assert np.array_equal(contact[:, 0], contact[:, 3]) and np.array_equal(contact[:, 1], contact[:, 2])

    pub_gait.publish(GaitCommand(gait=42))
    for _ in range(20):
        executor.spin_once(timeout_sec=0.01)
    assert bgs.gait_request == TROT  # unknown id 42 rejected, trot kept
    pub_gait.publish(GaitCommand(gait=GaitCommand.AUTO))
    for _ in range(20):
        executor.spin_once(timeout_sec=0.01)
    assert bgs.gait_request == TROT  # AUTO is the selector's business
