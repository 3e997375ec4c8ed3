"""Helpers for the node tests of every package: run nodes in-process on one executor."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager


def standing_state(k: int):
    """A valid RobotState of a robot standing at tick k: what the scheduler, the selector and
    π_L expect from the estimator."""
    import numpy as np
    from lta_msgs.msg import RobotState

    from lta_sim import constants, conversions

    msg = RobotState(base_height=constants.NOMINAL_BASE_HEIGHT, valid=True)
    msg.header.stamp = conversions.stamp(k * constants.CONTROL_DT)
    msg.gravity_body = np.array([0.0, 0.0, 1.0])
    msg.q = constants.NOMINAL_Q.astype(float)
    msg.contact = [True] * 4
    return msg


def clock(k: int):
    """The bridge's /clock offering tick k: every tick-driven node takes only that tick, or the
    one after it (``lta_sim.ticks``)."""
    from rosgraph_msgs.msg import Clock

    from lta_sim import constants, conversions

    return Clock(clock=conversions.stamp(k * constants.CONTROL_DT))


def offer(executor, clock_publisher, k: int, *nodes) -> None:
    """Publish /clock at tick k and spin until each of ``nodes`` has heard it."""
    from lta_sim import conversions

    msg = clock(k)
    clock_publisher.publish(msg)
    spin_until(executor, lambda: all(n.ticks.core.clock.offered == conversions.nanoseconds(msg.clock) for n in nodes))


def wait_until(predicate: Callable[[], object], timeout: float = 10.0, period: float = 0.01) -> bool:
    """Poll ``predicate()`` every ``period`` s until it is true (True) or ``timeout`` s pass
    (False): for what another process does, where no executor is spun."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(period)
    return True


@contextmanager
def in_process(*node_factories: Callable) -> Iterator[tuple]:
    """rclpy.init, the given nodes plus a 'probe' node on one executor; yields (executor, probe, *nodes)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    nodes = [make() for make in node_factories]
    probe = rclpy.create_node("probe")
    executor = SingleThreadedExecutor()
    for node in (*nodes, probe):
        executor.add_node(node)
    try:
        yield (executor, probe, *nodes)
    finally:
        for node in (*nodes, probe):
            node.destroy_node()
        rclpy.try_shutdown()


def spin_until(executor, predicate: Callable[[], object], max_spins: int = 2000) -> None:
    """Spin until ``predicate()`` is true; fail after ``max_spins`` 10 ms spins."""
    for _ in range(max_spins):
        if predicate():
            return
        executor.spin_once(timeout_sec=0.01)
    raise AssertionError("condition not met while spinning")


def spin_for(executor, spins: int) -> None:
    for _ in range(spins):
        executor.spin_once(timeout_sec=0.01)


def wait_for_subscribers(executor, *publishers) -> None:
    """Spin until every publisher is matched with at least one subscription (DDS discovery)."""
    spin_until(executor, lambda: all(p.get_subscription_count() > 0 for p in publishers))


def wire(executor, probe, qos, listen: tuple, *publish: tuple) -> tuple:
    """The probe's side of a node test: subscribe to ``listen`` = (type, topic) and create a
    publisher per (type, topic) of ``publish``, matched with the node's subscriptions.

    Returns (the list the received messages are appended to, *publishers).
    """
    received: list = []
    probe.create_subscription(*listen, received.append, qos)
    publishers = [probe.create_publisher(msg_type, topic, qos) for msg_type, topic in publish]
    wait_for_subscribers(executor, *publishers)
    return (received, *publishers)
