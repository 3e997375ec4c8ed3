"""The estimator node: a standing robot's SensorState becomes a valid RobotState; NaN is contained
and makes it invalid, also from the first tick."""

from __future__ import annotations

import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from lta_msgs.msg import RobotState, SensorState  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_estimator.node import RELIABLE, EstimatorNode  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_core.ros.testing import in_process, offer, spin_until, wire  # noqa: E402


def standing_sensor(k: int) -> SensorState:
    msg = SensorState()
    msg.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
    msg.accelerometer = np.array([0.0, 0.0, constants.GRAVITY])
    msg.q = constants.NOMINAL_Q.astype(float)
    msg.foot_force = np.full(4, constants.TOTAL_MASS * constants.GRAVITY / 4)
    return msg


def test_standing_estimate_becomes_valid_and_nan_input_is_contained():
    with in_process(EstimatorNode) as (executor, probe, node):
        states, pub, pub_clock = wire(executor, probe, RELIABLE, (RobotState, "/lta/robot_state"),
                                      (SensorState, "/lta/sensor_state"), (Clock, "/clock"))
        for k in range(150):
            offer(executor, pub_clock, k, node)
            pub.publish(standing_sensor(k))
            spin_until(executor, lambda: len(states) > k)
        last = states[-1]
        # The start-up window after the (construction's) reset is valid for π_L, converged or not.
        assert all(state.valid for state in states)
        assert conversions.seconds(last.header.stamp) == pytest.approx(149 * constants.CONTROL_DT)
        assert np.allclose(last.gravity_body, [0, 0, 1], atol=1e-3)
        assert np.allclose(last.v_body, 0, atol=0.02)
        assert all(last.contact)
        assert abs(last.base_height - constants.NOMINAL_BASE_HEIGHT) < 0.02

        bad = standing_sensor(150)
        bad.gyro = np.array([math.nan, 0.0, 0.0])
        offer(executor, pub_clock, 150, node)
        pub.publish(bad)
        spin_until(executor, lambda: len(states) > 150)
        fields = [states[-1].gravity_body, states[-1].v_body, [states[-1].base_height], states[-1].q]
        assert not states[-1].valid                     # lost: π_L must not act on it
        assert all(np.all(np.isfinite(f)) for f in fields)


def test_a_robot_whose_sensors_are_bad_from_the_first_tick_is_never_valid():
    with in_process(EstimatorNode) as (executor, probe, node):
        states, pub, pub_clock = wire(executor, probe, RELIABLE, (RobotState, "/lta/robot_state"),
                                      (SensorState, "/lta/sensor_state"), (Clock, "/clock"))
        for k in range(5):
            offer(executor, pub_clock, k, node)
            bad = standing_sensor(k)
            bad.gyro = np.array([math.nan, 0.0, 0.0])
            pub.publish(bad)
            spin_until(executor, lambda: len(states) > k)
        offer(executor, pub_clock, 5, node)
        pub.publish(standing_sensor(5))                 # the first finite sample restarts it, lost
        spin_until(executor, lambda: len(states) > 5)
        assert not any(state.valid for state in states)
