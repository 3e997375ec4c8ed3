"""Test-wide settings: each pytest run gets its own ROS domain, discovery stays on loopback."""

import os
import random

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# Separate concurrent test runs (and a stack a developer has running) from each other.
os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(1, 100))


@pytest.fixture
def ros_node():
    """A plain rclpy node for a test to publish and subscribe with; rclpy is shut down after."""
    rclpy = pytest.importorskip("rclpy")
    rclpy.init()
    node = rclpy.create_node("lta_test_probe")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()
