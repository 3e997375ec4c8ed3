"""The whole control chain in lockstep, in one process: a reset starts a new episode that every
node follows, and bursts of bad stamps (issue 16) do not stop the chain (docs/tick_protocol.md)."""

from __future__ import annotations

import time
from functools import partial

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from lta_msgs.msg import GaitCommand, GaitReference, RobotState, SensorState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from lta_bgs.node import GaitSchedulerNode  # noqa: E402
from lta_bringup.command_script import CommandScriptNode  # noqa: E402
from lta_estimator.node import EstimatorNode  # noqa: E402
from lta_policies import SHIPPED_LOCOMOTION_POLICY  # noqa: E402
from lta_policies.gait_selector_node import GaitSelectorNode  # noqa: E402
from lta_policies.locomotion_node import LocomotionPolicyNode  # noqa: E402
from lta_core import constants  # noqa: E402
from lta_core.ros import conversions  # noqa: E402
from lta_sim.bridge_node import BridgeNode  # noqa: E402
from lta_core.ros.node_runtime import reliable_qos  # noqa: E402
from lta_core.ros.testing import in_process, wait_for_subscribers  # noqa: E402

pytestmark = pytest.mark.skipif(not SHIPPED_LOCOMOTION_POLICY.is_file(), reason="no shipped π_L")
RELIABLE = reliable_qos()


def with_params(node_class, **params):
    args = ["--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
    return partial(node_class, cli_args=args)


@pytest.fixture
def stack(tmp_path):
    """(executor, probe, bridge, [estimator, scheduler, selector, π_L]) as ``run sim --speed 0``
    with a script that walks at 0.5 m/s wires them."""
    script = tmp_path / "walk.yaml"
    script.write_text(yaml.safe_dump([{"t": 0.0, "vx": 0.5, "gait": "auto"}]))
    factories = (
        with_params(BridgeNode, mode="lockstep", speed=0.0, stand_without_commands=True, status_period=0.0,
                    wait_for_command_script=True),
        EstimatorNode, with_params(GaitSchedulerNode, wait_for_gait_command=True),
        with_params(GaitSelectorNode, wait_for_command_script=True), LocomotionPolicyNode,
        with_params(CommandScriptNode, script=str(script)))
    with in_process(*factories) as (executor, probe, bridge, *controllers, _):
        yield executor, probe, bridge, controllers


def spin_until(executor, predicate, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "the chain stopped"
        executor.spin_once(timeout_sec=0.01)


def test_a_reset_starts_a_new_episode_every_node_follows_and_the_robot_walks_on(stack):
    executor, probe, bridge, controllers = stack
    spin_until(executor, lambda: bridge.sim_time >= 1.0)
    reset = probe.create_client(Trigger, "/lta/sim/reset")
    assert reset.wait_for_service(timeout_sec=10)
    future = reset.call_async(Trigger.Request())
    spin_until(executor, future.done)
    assert future.result().success and bridge.episode == 1
    start = bridge.truth.base_position[0, :2].copy()
    spin_until(executor, lambda: bridge.sim_time >= 2.0)  # ticks advance after the reset
    assert all(node.ticks.core.clock.episode == 1 for node in controllers)
    assert not bridge.truth.fallen[0]
    assert bridge.truth.base_position[0, 0] - start[0] > 0.5  # it walked on, about 0.5 m/s


def test_bursts_of_bad_stamps_are_dropped_naming_their_publisher_and_the_chain_runs_on(stack):
    executor, probe, bridge, controllers = stack
    lines = []
    for node in controllers:
        node.reject.warn = lines.append
    pubs = {msg_type: probe.create_publisher(msg_type, topic, RELIABLE) for msg_type, topic in (
        (SensorState, "/lta/sensor_state"), (RobotState, "/lta/robot_state"),
        (GaitCommand, "/lta/gait_command"), (GaitReference, "/lta/gait_reference"))}
    wait_for_subscribers(executor, *pubs.values())
    spin_until(executor, lambda: bridge.sim_time >= 0.5)

    def stamped(msg_type, seconds_ahead: float):
        msg = msg_type()
        msg.header.stamp = conversions.stamp(bridge.sim_time + seconds_ahead)
        return msg

    # The bursts: one SensorState and one RobotState 1e6 s ahead, 20 future-stamped
    # GaitCommand and GaitReference (the ticks after the offered one and far ahead).
    pubs[SensorState].publish(stamped(SensorState, 1e6))
    pubs[RobotState].publish(stamped(RobotState, 1e6))
    for k in range(1, 21):
        for msg_type in (GaitCommand, GaitReference):
            pubs[msg_type].publish(stamped(msg_type, (k if k < 10 else 1e3 * k) * constants.CONTROL_DT))
    t_burst = bridge.sim_time
    spin_until(executor, lambda: bridge.sim_time >= t_burst + 1.0, timeout_s=30.0)
    assert not bridge.truth.fallen[0]
    ahead = [line for line in lines if "ahead of the bridge's clock" in line]
    for topic in ("/lta/sensor_state", "/lta/robot_state", "/lta/gait_command", "/lta/gait_reference"):
        assert any(line.startswith(f"rejected {topic} (published by ") and "/probe" in line
                   for line in ahead), (topic, lines)
