"""Every lta_msgs message crosses a process boundary through rclpy with equal field values."""

from __future__ import annotations

import random
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from lta_bringup.msg_values import LTA_MESSAGES, as_plain, filled, message_class  # noqa: E402
from lta_core import constants  # noqa: E402

REPEATS = 3
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)


def expected(name: str, index: int):
    return filled(message_class(f"lta_msgs/msg/{name}"), random.Random(f"{name}-{index}"))


def publish_all() -> None:
    """Child process: publish REPEATS filled instances of every message, then linger."""
    rclpy.init()
    node = rclpy.create_node("roundtrip_publisher")
    publishers = {n: node.create_publisher(message_class(f"lta_msgs/msg/{n}"), f"/lta/test/{n}", QOS)
                  for n in LTA_MESSAGES}
    for name, pub in publishers.items():
        for i in range(REPEATS):
            pub.publish(expected(name, i))
    print("published", flush=True)
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)


def test_every_message_round_trips_between_processes():
    rclpy.init()
    node = rclpy.create_node("roundtrip_subscriber")
    received: dict[str, list] = {n: [] for n in LTA_MESSAGES}
    for name in LTA_MESSAGES:
        node.create_subscription(message_class(f"lta_msgs/msg/{name}"), f"/lta/test/{name}",
                                 lambda msg, n=name: received[n].append(msg), QOS)
    child = subprocess.Popen([sys.executable, __file__, "publish"], stdout=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and any(len(v) < REPEATS for v in received.values()):
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        child.kill()
        child.wait()
        node.destroy_node()
        rclpy.try_shutdown()
    for name in LTA_MESSAGES:
        assert len(received[name]) == REPEATS, f"{name}: got {len(received[name])} of {REPEATS}"
        for i, msg in enumerate(received[name]):
            assert as_plain(msg) == as_plain(expected(name, i)), name


def test_gait_ids_and_orders_are_the_documented_ones():
    gait = message_class("lta_msgs/msg/GaitCommand")
    ids = [gait.STAND, gait.TROT, gait.RUN, gait.BOUND, gait.PRONK, gait.LIMP, gait.AMBLE, gait.HOP]
    assert ids == list(range(8))
    assert gait.AUTO not in ids
    sensor = message_class("lta_msgs/msg/SensorState")()
    assert len(sensor.q) == constants.NUM_JOINTS and len(sensor.foot_force) == constants.NUM_LEGS


if __name__ == "__main__" and sys.argv[1:] == ["publish"]:
    publish_all()
