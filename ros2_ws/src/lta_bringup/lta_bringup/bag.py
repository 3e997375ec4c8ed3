"""Bag tools for LTA's MCAP recordings (the pip wheels have no ``ros2 bag``).

    python -m lta_bringup.bag info FILE
    python -m lta_bringup.bag echo FILE --topic T [--limit N]
    python -m lta_bringup.bag viz FILE -o OUT [--robot-description primitives|package]
    python -m lta_bringup.bag recover FILE -o OUT

All read files that a crash left without a summary: the complete chunks are streamed and the
truncated tail is reported, not fatal. ``recover`` writes such a file's complete messages to a
finished MCAP (summary, indexes, statistics) that every reader opens (rosbags refuses a file
without its end: "File end magic is invalid"). ``viz`` writes a copy for Foxglove: the robot model,
/tf, /tf_static and markers added, played in simulated time (docs/foxglove/README.md).
"""

from __future__ import annotations

import argparse
import struct
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.records import Header
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


@dataclass
class TopicStats:
    type_name: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None


@dataclass
class BagContents:
    topics: dict[str, TopicStats] = field(default_factory=dict)
    truncated: str | None = None  # why reading stopped early, if it did

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def span_ns(self) -> tuple[int, int] | None:
        times = [t for s in self.topics.values() for t in (s.first_ns, s.last_ns) if t is not None]
        return (min(times), max(times)) if times else None


class RecordStream:
    """Streams (schema, channel, message) from an MCAP, complete or cut short by a crash."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.truncated: str | None = None
        self.profile = ""  # the header's, once read

    def messages(self) -> Iterator[tuple[Schema | None, Channel, Message]]:
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        with open(self.path, "rb") as stream:
            try:
                for record in StreamReader(stream, validate_crcs=True).records:
                    if isinstance(record, Header):
                        self.profile = record.profile
                    elif isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        channel = channels[record.channel_id]
                        yield schemas.get(channel.schema_id), channel, record
            except (McapError, ValueError, KeyError, struct.error) as error:
                self.truncated = f"{type(error).__name__} {error}".strip()

    def decoded(self, topics: set[str] | None = None) -> Iterator[tuple[Channel, Message, object | None]]:
        """(channel, message, decoded message) of ``topics`` (all if None), decoded with
        mcap-ros2-support; None where the file holds no definition for the message."""
        from mcap_ros2.decoder import DecoderFactory

        factory, decoders = DecoderFactory(), {}
        for schema, channel, message in self.messages():
            if topics is not None and channel.topic not in topics:
                continue
            if schema is None or not schema.data:
                yield channel, message, None
                continue
            if schema.id not in decoders:
                decoders[schema.id] = factory.decoder_for(channel.message_encoding, schema)
            yield channel, message, decoders[schema.id](message.data)


def read_contents(path: Path) -> BagContents:
    stream = RecordStream(path)
    contents = BagContents()
    for schema, channel, message in stream.messages():
        stats = contents.topics.setdefault(
            channel.topic, TopicStats(schema.name if schema else "?")
        )
        stats.count += 1
        stats.first_ns = message.log_time if stats.first_ns is None else min(stats.first_ns, message.log_time)
        stats.last_ns = message.log_time if stats.last_ns is None else max(stats.last_ns, message.log_time)
    contents.truncated = stream.truncated
    return contents


def recover(source: Path, target: Path) -> tuple[int, str | None]:
    """Copy every complete message of ``source`` (log and publish times, sequence numbers, its
    schemas and channels, the header's profile) to a finished MCAP ``target``. Returns the number
    of messages and why ``source`` ended early (None: it was complete). Channels that carry no
    message are not copied."""
    stream = RecordStream(source)
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    count = 0
    with open(target, "wb") as out:
        writer = None
        for schema, channel, message in stream.messages():
            if writer is None:  # the header (profile) is the file's first record
                writer = Writer(out, compression=CompressionType.ZSTD)
                writer.start(profile=stream.profile, library="lta_bringup.bag recover")
            if schema is not None and schema.id not in schema_ids:
                schema_ids[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channel_ids:
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schema_ids[schema.id] if schema is not None else 0, dict(channel.metadata))
            writer.add_message(channel_ids[channel.id], log_time=message.log_time, data=message.data,
                               publish_time=message.publish_time, sequence=message.sequence)
            count += 1
        if writer is None:
            writer = Writer(out, compression=CompressionType.ZSTD)
            writer.start(profile=stream.profile, library="lta_bringup.bag recover")
        writer.finish()
    return count, stream.truncated


def format_info(path: Path, contents: BagContents) -> str:
    lines = [f"file:      {path} ({path.stat().st_size / 1e6:.2f} MB)"]
    span = contents.span_ns
    duration = (span[1] - span[0]) / 1e9 if span else 0.0
    lines.append(f"duration:  {duration:.3f} s")
    lines.append(f"messages:  {contents.message_count}")
    if contents.truncated:
        lines.append(f"truncated: yes, the file ends inside a record ({contents.truncated}); "
                     "complete chunks were read")
    lines.append(f"topics:    {len(contents.topics)}")
    width = max((len(t) for t in contents.topics), default=5)
    for topic, stats in sorted(contents.topics.items()):
        span_s = ((stats.last_ns or 0) - (stats.first_ns or 0)) / 1e9
        rate = (stats.count - 1) / span_s if stats.count > 1 and span_s > 0 else 0.0
        lines.append(f"  {topic:<{width}}  {stats.count:>8} msgs  {rate:8.1f} Hz  {stats.type_name}")
    return "\n".join(lines)


def echo(path: Path, topic: str, limit: int | None, out=None) -> int:
    out = out or sys.stdout
    shown = 0
    stream = RecordStream(path)
    for _, message, msg in stream.decoded({topic}):
        if msg is None:
            print(f"--- {message.log_time}: {len(message.data)} bytes (no definition recorded)", file=out)
        else:
            print(f"--- {message.log_time}", file=out)
            print(msg, file=out)
        shown += 1
        if limit is not None and shown >= limit:
            break
    if stream.truncated:
        print(f"(file truncated: {stream.truncated})", file=sys.stderr)
    return shown


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_bringup.bag", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    info_p = sub.add_parser("info", help="topics, types, message counts, rates and duration")
    info_p.add_argument("file", type=Path)
    echo_p = sub.add_parser("echo", help="print the decoded messages of one topic")
    echo_p.add_argument("file", type=Path)
    echo_p.add_argument("--topic", required=True, help="topic to print, e.g. /lta/sensor_state")
    echo_p.add_argument("--limit", type=int, default=None, help="stop after N messages")
    viz_p = sub.add_parser(
        "viz", help="copy for Foxglove: add /robot_description, /tf, /tf_static and /lta/viz/markers, "
        "log times in simulated time",
        description="Copy a recording for Foxglove's 3D panel: the A1's URDF on /robot_description, its "
        "TF tree on /tf and /tf_static, and markers on /lta/viz/markers (feet by contact, the BGS's "
        "reference feet and swing apex, commanded and actual velocity). The copy plays in simulated "
        "time. Open it with the layout docs/foxglove/lta_layout.json (see docs/foxglove/README.md).")
    viz_p.add_argument("file", type=Path, help="a recording of `run sim` (needs /lta/sim/ground_truth)")
    viz_p.add_argument("-o", "--output", type=Path, required=True, help="MCAP file to write")
    viz_p.add_argument("--robot-description", choices=("primitives", "package"), default="primitives",
                       help="primitives: the URDF's boxes, cylinders and spheres, loads anywhere "
                       "(default); package: the meshes as package://a1/... (Foxglove desktop with "
                       "the pybullet_data folder on its ROS package path)")
    rec_p = sub.add_parser(
        "recover", help="finish a file a crash cut short: its complete messages, with summary and index",
        description="Write the complete messages of a recording that a crash cut short (a recorder killed "
        "with SIGKILL, a full disk) to a finished MCAP: summary, indexes and statistics, readable by "
        "rosbags, mcap-ros2-support and Foxglove. The messages after the last complete chunk are lost "
        "(at most the recorder's flush period, 1 s). A complete file is copied as it is.")
    rec_p.add_argument("file", type=Path, help="the cut-short MCAP")
    rec_p.add_argument("-o", "--output", type=Path, required=True, help="MCAP file to write (not FILE)")
    args = parser.parse_args(argv)

    if not args.file.is_file():
        parser.error(f"no such file: {args.file}")
    if args.command == "info":
        print(format_info(args.file, read_contents(args.file)))
        return 0
    if args.command == "recover":
        if args.output.resolve() == args.file.resolve():
            parser.error("recover: -o must name another file than FILE")
        try:
            count, truncated = recover(args.file, args.output)
        except OSError as error:
            print(f"error: cannot write {args.output}: {error.strerror}", file=sys.stderr)
            return 1
        ended = f"it ended inside a record ({truncated})" if truncated else "it was complete"
        print(f"wrote {args.output}: {count} messages of {args.file}; {ended}")
        return 0
    if args.command == "viz":
        from lta_bringup.viz import write_viz

        try:
            counts = write_viz(args.file, args.output, args.robot_description)
        except ValueError as error:
            print(f"error: {error}", file=sys.stderr)
            return 1
        added = ", ".join(f"{topic} {count}" for topic, count in counts.items())
        print(f"wrote {args.output}: the recording in simulated time, plus {added} messages")
        return 0
    contents = read_contents(args.file)
    if args.topic not in contents.topics:
        known = ", ".join(sorted(contents.topics)) or "none"
        print(f"error: topic {args.topic} is not in {args.file} (topics: {known})", file=sys.stderr)
        return 1
    echo(args.file, args.topic, args.limit)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
