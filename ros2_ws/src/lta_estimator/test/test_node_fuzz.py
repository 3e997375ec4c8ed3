"""The estimator node fed random and adversarial SensorState and GaitReference: no handler
raises, and every RobotState it publishes is finite."""

from __future__ import annotations

from functools import partial
from operator import attrgetter

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from lta_estimator.node import EstimatorNode  # noqa: E402
from lta_core.ros.fuzzing import Captured, gait_references, sensor_states, stamps  # noqa: E402
from lta_core.inputs import robot_state_problem, stamp_problem  # noqa: E402
from lta_core.ros.testing import in_process  # noqa: E402


@pytest.fixture(scope="module")
def estimator():
    with_prior = partial(EstimatorNode, cli_args=["--ros-args", "-p", "use_contact_prior:=true"])
    with in_process(with_prior) as (_, _, node):
        node.pub = Captured()
        yield node


@settings(max_examples=150, deadline=None)
@given(events=st.lists(st.one_of(
    st.tuples(st.just("on_sensor"), sensor_states()), st.tuples(st.just("on_reference"), gait_references()),
    st.tuples(st.just("ticks.on_clock"), st.builds(Clock, clock=stamps()))), max_size=12))
def test_the_estimator_survives_any_messages_and_publishes_only_finite_states(estimator, events):
    estimator.pub.clear()
    for handler, msg in events:
        attrgetter(handler)(estimator)(msg)
    for out in estimator.pub:
        assert robot_state_problem(out) is None and stamp_problem(out.header.stamp) is None
    sensors = [msg for handler, msg in events if handler == "on_sensor"]
    if any(stamp_problem(msg.header.stamp) for msg in sensors):
        assert len(estimator.pub) < len(sensors)  # a malformed stamp is dropped, not answered
    if estimator.prior is not None:
        assert np.isin(estimator.prior, (0.0, 1.0)).all()
