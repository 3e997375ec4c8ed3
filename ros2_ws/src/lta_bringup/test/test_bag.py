"""`bag info` and `bag echo` report what a recording holds, complete or truncated."""

from __future__ import annotations

import random

from mcap.writer import Writer

from lta_bringup.bag import format_info, main, read_contents
from lta_bringup.msg_definitions import full_definition
from lta_bringup.msg_values import filled, message_class
from rclpy.serialization import serialize_message

COUNTS = {"/lta/sensor_state": 50, "/cmd_vel": 7}
TYPES = {"/lta/sensor_state": "lta_msgs/msg/SensorState", "/cmd_vel": "geometry_msgs/msg/Twist"}


def write_bag(path, counts=COUNTS, finish=True):
    stream = open(path, "wb")
    writer = Writer(stream, chunk_size=2048)
    writer.start(profile="ros2")
    rng = random.Random(0)
    for topic, count in counts.items():
        schema = writer.register_schema(TYPES[topic], "ros2msg", full_definition(TYPES[topic]).encode())
        channel = writer.register_channel(topic, "cdr", schema)
        for i in range(count):
            data = serialize_message(filled(message_class(TYPES[topic]), rng))
            writer.add_message(channel, log_time=i * 10_000_000, publish_time=i * 10_000_000, data=data)
    if finish:
        writer.finish()
    else:
        writer.flush()
    stream.close()


def test_info_counts_topics_and_rates(tmp_path, capsys):
    path = tmp_path / "a.mcap"
    write_bag(path)
    contents = read_contents(path)
    assert {t: s.count for t, s in contents.topics.items()} == COUNTS
    assert contents.truncated is None
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "messages:  57" in out
    assert "/lta/sensor_state" in out and "50 msgs" in out and "100.0 Hz" in out
    assert "lta_msgs/msg/SensorState" in out


def test_info_reads_a_file_without_summary(tmp_path):
    path = tmp_path / "cut.mcap"
    write_bag(path, finish=False)
    with open(path, "ab") as f:
        f.write(b"\x05\x10\x00")  # a record cut off mid-header, as a crash leaves it
    contents = read_contents(path)
    assert contents.truncated and {t: s.count for t, s in contents.topics.items()} == COUNTS
    assert "truncated: yes" in format_info(path, contents)


def test_echo_decodes_messages_and_rejects_unknown_topics(tmp_path, capsys):
    path = tmp_path / "a.mcap"
    write_bag(path)
    assert main(["echo", str(path), "--topic", "/cmd_vel", "--limit", "3"]) == 0
    out = capsys.readouterr().out
    assert out.count("---") == 3 and "linear" in out
    assert main(["echo", str(path), "--topic", "/nope"]) == 1
    assert "topics: /cmd_vel, /lta/sensor_state" in capsys.readouterr().err
