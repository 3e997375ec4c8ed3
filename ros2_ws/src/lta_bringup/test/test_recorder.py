"""The recorder's MCAP decodes back to exactly what was published, with two independent readers."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

from lta_bringup import bag  # noqa: E402
from lta_bringup.bag import read_contents  # noqa: E402
from lta_bringup.msg_values import as_plain, filled, message_class  # noqa: E402
from lta_core.ros.node_runtime import READY_LINE  # noqa: E402
from lta_core.ros.testing import wait_until  # noqa: E402

TYPES = {
    "/lta/test/sensor_state": "lta_msgs/msg/SensorState",
    "/lta/test/gait_reference": "lta_msgs/msg/GaitReference",
    "/lta/test/ground_truth": "lta_msgs/msg/SimGroundTruth",
    "/cmd_vel": "geometry_msgs/msg/Twist",
}
COUNT = 150


def start_recorder(path: Path, flush_period: float = 1.0) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-m", "lta_bringup.recorder", "--ros-args",
         "-p", f"path:={path}", "-p", f"flush_period:={flush_period}", "-p", "chunk_size:=65536",
         # Only this test's topics: other tests' nodes may share the ROS domain.
         "-p", "topic_prefixes:=['/lta/test/']", "-p", "topics:=['/cmd_vel']"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True,
    )
    deadline = time.monotonic() + 30
    for line in proc.stdout:
        if line.strip() == READY_LINE:
            return proc
        assert time.monotonic() < deadline, "recorder not ready"
    raise AssertionError(f"recorder exited with {proc.wait()}")


def publish(node, count: int, period_s: float = 0.0) -> dict[str, list]:
    qos = QoSProfile(depth=count, reliability=ReliabilityPolicy.RELIABLE)
    pubs = {t: node.create_publisher(message_class(ty), t, qos) for t, ty in TYPES.items()}
    deadline = time.monotonic() + 20
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        assert time.monotonic() < deadline, "recorder never subscribed"
        rclpy.spin_once(node, timeout_sec=0.05)
    sent: dict[str, list] = {t: [] for t in TYPES}
    for i in range(count):
        for topic, pub in pubs.items():
            msg = filled(message_class(TYPES[topic]), random.Random(f"{topic}{i}"))
            pub.publish(msg)
            sent[topic].append(as_plain(msg))
        if period_s:
            time.sleep(period_s)
    # Reliable delivery: wait until the recorder has acknowledged everything.
    for pub in pubs.values():
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    return sent


def assert_both_readers_decode(path: Path, sent: dict[str, list], count: int) -> None:
    """mcap-ros2-support (through the summary) and rosbags read back exactly ``sent``."""
    decoded: dict[str, list] = {t: [] for t in TYPES}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == count * len(TYPES)
        for schema, channel, _, msg in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert "offered_qos_profiles" in channel.metadata
            decoded[channel.topic].append(msg)
    for topic in TYPES:
        assert len(decoded[topic]) == count
        for got, want in zip(decoded[topic], sent[topic]):
            assert as_plain(got) == want, topic

    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TYPES
        by_topic: dict[str, list] = {t: [] for t in TYPES}
        for connection, _, raw in reader.messages():
            by_topic[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    for topic in TYPES:
        assert len(by_topic[topic]) == count
        for got, want in zip(by_topic[topic], sent[topic]):
            assert as_plain(got) == want, topic


def test_recording_decodes_to_the_published_messages(tmp_path, ros_node):
    path = tmp_path / "run.mcap"
    recorder = start_recorder(path)
    sent = publish(ros_node, COUNT)
    os.killpg(recorder.pid, signal.SIGINT)
    tail = recorder.communicate(timeout=20)[0]
    assert recorder.returncode == 0, tail
    assert f"wrote {COUNT * len(TYPES)} messages" in tail

    assert_both_readers_decode(path, sent, COUNT)
    assert read_contents(path).message_count == COUNT * len(TYPES)


def test_a_killed_recorder_leaves_its_flushed_chunks_readable(tmp_path, ros_node):
    path = tmp_path / "crash.mcap"
    recorder = start_recorder(path, flush_period=0.2)
    publish(ros_node, 100, period_s=0.01)
    # The recorder flushes every flush_period; a loaded machine may take longer than one period
    # to deliver everything, so wait for the file to hold it all, then kill.
    flushed = lambda: path.stat().st_size > 0 and read_contents(path).message_count >= 100 * len(TYPES)  # noqa: E731
    assert wait_until(flushed, timeout=20, period=0.1), "the recorder never flushed what was published"
    os.killpg(recorder.pid, signal.SIGKILL)
    recorder.wait(timeout=10)
    contents = read_contents(path)
    assert contents.truncated is not None  # no footer: the crash is detected, not fatal
    assert contents.message_count == 100 * len(TYPES)


def test_bag_recover_finishes_a_killed_recording_for_every_reader(tmp_path, ros_node, capsys):
    from rosbags.highlevel import AnyReader, AnyReaderError

    path, fixed = tmp_path / "crash.mcap", tmp_path / "fixed.mcap"
    recorder = start_recorder(path, flush_period=0.2)
    sent = publish(ros_node, 100, period_s=0.005)
    flushed = lambda: path.stat().st_size > 0 and read_contents(path).message_count >= 100 * len(TYPES)  # noqa: E731
    assert wait_until(flushed, timeout=20, period=0.1), "the recorder never flushed what was published"
    os.killpg(recorder.pid, signal.SIGKILL)
    recorder.wait(timeout=10)
    with pytest.raises(AnyReaderError, match="magic"):  # what the issue saw: rosbags refuses the cut file
        with AnyReader([path]):
            pass

    assert bag.main(["recover", str(path), "-o", str(fixed)]) == 0
    assert f"{100 * len(TYPES)} messages" in capsys.readouterr().out
    assert_both_readers_decode(fixed, sent, 100)
    assert read_contents(fixed).truncated is None
