"""The estimator node's ``source:=truth`` (the no_se ablation in the stack), in-process: its
RobotState is the training env's ``truth_state_of`` of the same tick, field by field, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from lta_msgs.msg import RobotState, SensorState, SimGroundTruth  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_estimator.estimator import EstimatedState  # noqa: E402
from lta_estimator.node import RELIABLE, EstimatorNode, estimated_state  # noqa: E402
from lta_policies.env import truth_state_of  # noqa: E402
from lta_core import constants, topics  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.node_runtime import NodeConfigError  # noqa: E402
from lta_core.ros.testing import in_process, offer, spin_for, spin_until, wire  # noqa: E402
from lta_sim.backend import MujocoBackend  # noqa: E402

TICKS = 40


def truth_estimator(source: str = "truth") -> EstimatorNode:
    return EstimatorNode(parameter_overrides=[Parameter("source", value=source)])


def tumbling_robot():
    """(SensorData, GroundTruth) of TICKS ticks of the simulated A1 under random joint targets:
    tilted, turning, moving, its feet on and off the ground."""
    backend = MujocoBackend(1, seed=0)
    backend.reset()
    rng = np.random.default_rng(0)
    ticks = [backend.step(constants.NOMINAL_Q[None] + 0.4 * rng.standard_normal((1, constants.NUM_JOINTS)))
             for _ in range(TICKS)]
    backend.close()
    return ticks


def test_truth_source_answers_each_tick_with_the_env_s_truth_state():
    ticks = tumbling_robot()
    contacts = {tuple(truth.foot_contact[0]) for _, truth in ticks}
    assert len(contacts) > 1 and any(0 < sum(c) < 4 for c in contacts)   # the contacts do change
    assert min(truth.gravity_body[0, 2] for _, truth in ticks) < 0.999     # and the base tilts
    with in_process(truth_estimator) as (executor, probe, node):
        states, pub_sensor, pub_truth, pub_clock = wire(
            executor, probe, RELIABLE, (RobotState, topics.ROBOT_STATE), (SensorState, topics.SENSOR_STATE),
            (SimGroundTruth, topics.GROUND_TRUTH), (Clock, topics.CLOCK))
        for k, (sensor, truth) in enumerate(ticks):
            t = k * constants.CONTROL_DT
            offer(executor, pub_clock, k, node)
            parts = [(pub_truth, conversions.ground_truth_msg(truth, t, "flat", 0)),
                     (pub_sensor, conversions.sensor_state_msg(sensor, t))]
            first, second = parts if k % 2 == 0 else parts[::-1]    # the bridge's order, and the other
            first[0].publish(first[1])
            spin_for(executor, 5)
            assert len(states) == k      # one part of the tick: no answer yet
            second[0].publish(second[1])
            spin_until(executor, lambda: len(states) > k)
            got, expected = estimated_state(states[k]), truth_state_of(sensor, truth)
            # The simulator's own gravity and velocities, bit for bit (the no_se env before this used them).
            np.testing.assert_array_equal(expected.gravity_body, truth.gravity_body)
            np.testing.assert_array_equal(expected.v_body, truth.base_linear_velocity_body)
            for field in dataclasses.fields(EstimatedState):
                np.testing.assert_array_equal(getattr(got, field.name), getattr(expected, field.name),
                                              err_msg=f"tick {k}: {field.name}")
            assert states[k].header.stamp == conversions.stamp(t)
        # A re-offered tick (the bridge's heartbeat sends both again) is answered again, once, the same.
        pub_truth.publish(conversions.ground_truth_msg(truth, t, "flat", 0))
        pub_sensor.publish(conversions.sensor_state_msg(sensor, t))
        spin_until(executor, lambda: len(states) > TICKS)
        spin_for(executor, 5)
        assert len(states) == TICKS + 1 and states[TICKS] == states[TICKS - 1]


def test_an_unknown_source_is_refused():
    rclpy.init()
    try:
        with pytest.raises(NodeConfigError, match="source must be estimator or truth, got 'oracle'"):
            truth_estimator("oracle")
    finally:
        rclpy.try_shutdown()
