"""The ROS side of the tick protocol (``lta_core.ticks``), shared by every tick-driven node.

``TickInputs`` hears the bridge's /clock, starts a new episode when it goes back (the node's own
``on_episode`` resets its core), passes each tick message through the protocol, answers re-offered
ticks and logs every drop, naming the topic and its publishers. Why: docs/tick_protocol.md.
"""

from __future__ import annotations

from typing import Callable

from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from lta_core import topics
from lta_core.ros import conversions
from lta_core.inputs import Problem, RejectLog, stamp_problem
from lta_core.ros.node_runtime import qos_for, reliable_qos
from lta_core.ticks import SCRIPT, TELEOP, CommandMode, TickProtocol



def publishers_of(node: Node, topic: str) -> str:
    """The nodes that publish ``topic``, for a log line: rclpy's MessageInfo carries no publisher
    id on Jazzy (only timestamps and sequence numbers), so a message cannot name its sender."""
    names = sorted({f"{e.node_namespace.rstrip('/')}/{e.node_name}" for e in node.get_publishers_info_by_topic(topic)})
    return f"published by {', '.join(names)}" if names else "no publisher known"


class TickInputs:
    """The tick protocol of ``node``: ``receive`` each message of a tick, ``answer`` the tick.
    Answers go out on ``node.pub``, the node's publisher of its tick output."""

    def __init__(self, node: Node, reject: RejectLog, control_dt: float, parts: tuple[str, ...],
                 replay_on: str | None = None, on_episode: Callable[[], None] = lambda: None) -> None:
        self.node, self.reject, self.on_episode = node, reject, on_episode
        self.core = TickProtocol(int(round(control_dt * 1e9)), parts, replay_on)
        node.create_subscription(Clock, topics.CLOCK, self.on_clock, reliable_qos())

    def on_clock(self, msg: Clock) -> None:
        if problem := stamp_problem(msg.clock):
            self.reject(topics.CLOCK, problem, "dropped")
            return
        if self.core.on_clock(conversions.nanoseconds(msg.clock)):
            self.node.get_logger().info(
                f"episode {self.core.clock.episode}: the bridge's clock went back to "
                f"{conversions.seconds(msg.clock):g} s, state reset")
            self.on_episode()

    def receive(self, topic: str, part: str, msg, value=None) -> dict | None:
        """``msg`` (or the ``value`` the node made of it) is ``part`` of tick ``msg.header.stamp``:
        the tick's inputs (part -> value) once they are all in; None when there is nothing to
        compute (waiting for another part, re-offered and answered again, or dropped)."""
        stamp = msg.header.stamp
        if problem := stamp_problem(stamp):
            self.reject(topic, problem, "dropped")
            return None
        step = self.core.receive(conversions.nanoseconds(stamp), part, msg if value is None else value)
        if step.drop:
            offered = self.core.clock.offered
            at = "" if offered is None else f", the bridge at {offered * 1e-9:.3f} s"
            self.reject(topic, Problem(step.drop, f"stamp {conversions.seconds(stamp):.3f} s{at}"), "dropped",
                        source=lambda: publishers_of(self.node, topic))
        elif step.replay is not None:
            self.node.pub.publish(step.replay)
        return step.inputs or None

    def answer(self, msg) -> None:
        """Publish the answer to the tick of ``msg.header.stamp`` and keep it for a re-offer."""
        self.core.answered(conversions.nanoseconds(msg.header.stamp), msg)
        self.node.pub.publish(msg)


class ModeFollower:
    """The command mode (``ticks.CommandMode``) as the script player announces it."""

    def __init__(self, node: Node, reject: RejectLog, script_in_stack: bool,
                 on_change: Callable[[], None] = lambda: None) -> None:
        self.node, self.reject, self.on_change = node, reject, on_change
        self.core = CommandMode(script_in_stack)
        if script_in_stack:
            node.create_subscription(String, topics.COMMAND_MODE, self.on_mode, qos_for(topics.COMMAND_MODE))

    @property
    def scripted(self) -> bool:
        return self.core.scripted

    def on_mode(self, msg: String) -> None:
        before = self.core.mode
        if not self.core.on_announced(msg.data):
            self.reject(topics.COMMAND_MODE, Problem("unknown command mode", f"{msg.data!r}, valid: {SCRIPT}, {TELEOP}"),
                        f"staying in {before}")
        elif self.core.mode != before:
            self.on_change()
