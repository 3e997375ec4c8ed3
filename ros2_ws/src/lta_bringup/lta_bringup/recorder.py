"""MCAP recorder node: every /lta/... topic plus /cmd_vel and /clock, as serialized CDR.

Writes the MCAP ROS 2 profile (schema encoding ``ros2msg`` with the full definition text,
message encoding ``cdr``, channel metadata ``offered_qos_profiles``), zstd-compressed chunks.
The messages are never decoded here: raw subscriptions hand over the bytes, so a type the
recorder cannot describe is still recorded (with an empty schema and a warning).

Crash safety: the writer closes a chunk at ``chunk_size`` bytes and at least every
``flush_period`` seconds and flushes it to the file, so a killed recorder loses at most the
messages of the last flush period; the chunks before it stay readable
(``python -m lta_bringup.bag recover`` finishes such a file).

Nothing lost (docs/reliability.md, "Recordings lose nothing"): every /clock it has written is
echoed on ``topics.RECORDER_PROGRESS``; a lockstep bridge offers no tick far ahead of it
(``lta_bringup.recorded_bridge``), and the stack's processes wait before they start until this
recorder has matched their publishers (``lta_bringup.record_gate``).
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from lta_bringup.msg_definitions import DefinitionNotFound, full_definition
from lta_core.ros.node_runtime import NodeConfigError, qos_for, run_node
from lta_core import topics

DEFAULT_TOPIC_PREFIXES = ("/lta/",)
DEFAULT_TOPICS = (topics.CMD_VEL, topics.CLOCK)
RECORD_DEPTH = 1000  # deep queue: a slow write must not drop messages
NODE_NAME = "lta_recorder"
# The newest /clock written (its bytes, echoed): what a lockstep bridge waits for. Latched, so a
# bridge that subscribes late still learns it; not itself recorded.


def records(topic: str, prefixes=DEFAULT_TOPIC_PREFIXES, extra_topics=DEFAULT_TOPICS) -> bool:
    """Whether the recorder records ``topic`` (the one rule, also used by the record gate)."""
    return topic != topics.RECORDER_PROGRESS and (topic in extra_topics or topic.startswith(tuple(prefixes)))


def qos_yaml(profiles) -> str:
    """Offered QoS of the publishers, in rosbag2's ``offered_qos_profiles`` YAML layout."""

    def duration(d) -> str:
        ns = d.nanoseconds
        return f"\n    sec: {ns // 10**9}\n    nsec: {ns % 10**9}"

    entries = []
    for qos in profiles:
        entries.append(
            f"- history: {int(qos.history)}\n  depth: {qos.depth}\n"
            f"  reliability: {int(qos.reliability)}\n  durability: {int(qos.durability)}\n"
            f"  deadline:{duration(qos.deadline)}\n  lifespan:{duration(qos.lifespan)}\n"
            f"  liveliness: {int(qos.liveliness)}\n"
            f"  liveliness_lease_duration:{duration(qos.liveliness_lease_duration)}\n"
            f"  avoid_ros_namespace_conventions: {str(qos.avoid_ros_namespace_conventions).lower()}"
        )
    return "\n".join(entries) if entries else "[]"


def subscription_qos(profiles) -> QoSProfile:
    """Reliable only if every publisher is reliable, transient-local only if every publisher is
    (then what was latched before the recorder subscribed is recorded too): no publisher is left
    unmatched."""
    reliable = bool(profiles) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=RECORD_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class Recorder(Node):
    def __init__(self, **node_options) -> None:
        super().__init__(NODE_NAME, **node_options)
        path = self.declare_parameter("path", "recordings/lta.mcap").value
        self.prefixes = tuple(self.declare_parameter("topic_prefixes", list(DEFAULT_TOPIC_PREFIXES)).value)
        self.extra_topics = set(self.declare_parameter("topics", list(DEFAULT_TOPICS)).value)
        chunk_size = self.declare_parameter("chunk_size", 1024 * 1024).value
        flush_period = self.declare_parameter("flush_period", 1.0).value
        discovery_period = self.declare_parameter("discovery_period", 0.2).value

        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.stream = open(self.path, "wb")
        except OSError as error:
            raise NodeConfigError(f"cannot write the recording {self.path}: {error.strerror}") from error
        self.writer = Writer(self.stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self.writer.start(profile="ros2", library="lta_bringup.recorder")
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.subscriptions_by_topic = {}
        self.closed = False
        # After SIGINT, keep writing what the subscriptions have already received.
        self.drain_seconds = float(self.declare_parameter("drain_seconds", 0.5).value)
        self.pub_progress = self.create_publisher(
            Clock, topics.RECORDER_PROGRESS, qos_for(topics.RECORDER_PROGRESS))

        self.discover()
        self.create_timer(discovery_period, self.discover)
        self.create_timer(flush_period, self.flush)
        self.get_logger().info(f"recording to {self.path}")

    def wanted(self, topic: str) -> bool:
        return records(topic, self.prefixes, self.extra_topics)

    def discover(self) -> None:
        """Subscribe to every wanted topic that has appeared since the last look."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or not self.wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            type_name = types[0]
            try:
                msg_class = self.message_class(type_name)
            except (ImportError, AttributeError, ValueError) as error:
                self.get_logger().warning(f"cannot subscribe to {topic} [{type_name}]: {error}")
                self.channels[topic] = -1  # do not retry every discovery tick
                continue
            profiles = [info.qos_profile for info in publishers]
            self.channels[topic] = self.writer.register_channel(
                topic=topic,
                message_encoding="cdr",
                schema_id=self.schema_id(type_name),
                metadata={"offered_qos_profiles": qos_yaml(profiles)},
            )
            self.counts[topic] = 0
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_class, topic, lambda data, t=topic: self.write(t, data),
                subscription_qos(profiles), raw=True,
            )
            self.get_logger().info(f"recording {topic} [{type_name}]")

    def schema_id(self, type_name: str) -> int:
        if type_name not in self.schemas:
            try:
                text = full_definition(type_name)
            except DefinitionNotFound as error:
                self.get_logger().warning(f"{type_name}: {error}; recording without a definition")
                text = ""
            self.schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding="ros2msg", data=text.encode()
            )
        return self.schemas[type_name]

    @staticmethod
    def message_class(type_name: str):
        package, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)

    def write(self, topic: str, data: bytes) -> None:
        now = time.time_ns()
        self.writer.add_message(
            channel_id=self.channels[topic], log_time=now, publish_time=now,
            data=data, sequence=self.counts[topic],
        )
        self.counts[topic] += 1
        if topic == topics.CLOCK:
            self.pub_progress.publish(data)  # the same type: the bytes go out as they came

    def flush(self) -> None:
        if not self.closed:
            self.writer.flush()

    def close(self) -> None:
        """Finish the file: summary, indexes, statistics. Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        self.writer.finish()
        self.stream.close()
        total = sum(self.counts.values())
        print(f"wrote {total} messages on {len(self.counts)} topics to {self.path}", flush=True)


def main(args: list[str] | None = None) -> int:
    return run_node(Recorder, args)


if __name__ == "__main__":
    raise SystemExit(main())
