"""A recording made ready for Foxglove: ``python -m lta_bringup.bag viz IN.mcap -o OUT.mcap``.

Copies every message of IN and adds, from its ground truth and gait references:
- ``/robot_description`` (std_msgs/String): the A1's URDF, once;
- ``/tf_static`` and ``/tf`` (tf2_msgs/TFMessage): the URDF's fixed joints once; per tick
  world -> trunk, world -> base_yaw and the 12 leg joints;
- ``/lta/viz/markers`` (visualization_msgs/MarkerArray): the feet coloured by contact, the
  reference feet coloured by reference contact, the swing apex, commanded and actual velocity.

Time: the copy plays in simulated time, as ``ros2 bag record --use-sim-time`` would record it.
Every message's log time is its receive time mapped onto the ground truth's stamps, so 1x
playback is the robot's real speed however fast the run was simulated; added messages carry
that time as their header stamp, the time Foxglove looks transforms up at. The output is pure
ROS 2 profile (ros2msg schemas, cdr messages).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lta_bgs.scheduler import BGSParams
from lta_core import constants, topics
from lta_sim.model import A1_URDF
from mcap.writer import CompressionType, Writer
from mcap_ros2._dynamic import serialize_dynamic
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import Marker

from lta_bringup import robot_model, viz_scene
from lta_bringup.bag import RecordStream
from lta_bringup.msg_definitions import full_definition
from lta_bringup.recorder import qos_yaml

ADDED = {
    topics.ROBOT_DESCRIPTION: "std_msgs/msg/String",
    topics.TF_STATIC: "tf2_msgs/msg/TFMessage",
    topics.TF: "tf2_msgs/msg/TFMessage",
    topics.VIZ_MARKERS: "visualization_msgs/msg/MarkerArray",
}
# Latched like robot_state_publisher's, so a late subscriber of a replay still gets them.
LATCHED = (topics.ROBOT_DESCRIPTION, topics.TF_STATIC)

DESCRIPTIONS = ("primitives", "package")
# package://a1/meshes/trunk.obj resolves with the pybullet wheel's pybullet_data/ as package path.
MESH_PACKAGE = "a1"

STANCE_RGB = (0.1, 0.75, 0.25)
SWING_RGB = (1.0, 0.55, 0.0)
COMMAND_RGB = (0.2, 0.45, 1.0)
ACTUAL_RGB = (0.9, 0.1, 0.6)
REFERENCE_ALPHA = 0.45      # reference feet are translucent, a little larger than the real ones


def robot_description(kind: str = "primitives") -> str:
    """The A1 URDF for a viewer: ``primitives`` needs no files, ``package`` keeps the meshes as
    package://a1/... URIs (Foxglove desktop with a ROS package path, or a live server)."""
    if kind not in DESCRIPTIONS:
        raise ValueError(f"unknown robot description {kind!r}; valid: {', '.join(DESCRIPTIONS)}")
    text = Path(A1_URDF).read_text()
    return robot_model.primitive_urdf(text) if kind == "primitives" else robot_model.package_urdf(text, MESH_PACKAGE)


@dataclass(frozen=True)
class Tracks:
    truth: viz_scene.TruthTrack
    truth_log_ns: np.ndarray        # (T,) the recorder's receive times of the ground truth
    reference: viz_scene.ReferenceTrack


def _ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def read_tracks(path: Path) -> Tracks:
    """Ground truth and gait references of a recording as arrays."""
    truth, reference = [], []
    for channel, message, msg in RecordStream(path).decoded({topics.GROUND_TRUTH, topics.GAIT_REFERENCE}):
        if msg is None:
            raise ValueError(f"{path}: {channel.topic} was recorded without a definition")
        (truth if channel.topic == topics.GROUND_TRUTH else reference).append((message.log_time, msg))
    if not truth:
        raise ValueError(f"{path} has no {topics.GROUND_TRUTH}: bag viz needs the simulator's ground truth")
    msgs = [m for _, m in truth]
    pose = [m.base_pose for m in msgs]
    track = viz_scene.TruthTrack(
        stamp_ns=np.array([_ns(m.header.stamp) for m in msgs], dtype=np.int64),
        base_position=np.array([[p.position.x, p.position.y, p.position.z] for p in pose]),
        base_quaternion=np.array([[p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z] for p in pose]),
        joint_q=np.array([m.qpos[7:] for m in msgs]),
        base_velocity=np.array([[m.base_twist.linear.x, m.base_twist.linear.y, m.base_twist.linear.z] for m in msgs]),
        base_height=np.array([m.base_height for m in msgs]),
        foot_position=np.array([m.foot_position for m in msgs]).reshape(-1, 4, 3),
        foot_contact=np.array([m.foot_contact for m in msgs], dtype=bool),
    )
    refs = [m for _, m in reference]
    foot_ref = np.array([[m.foot_x_ref, m.foot_y_ref, m.foot_z_ref] for m in refs]).reshape(-1, 3, 4)
    return Tracks(track, np.array([t for t, _ in truth], dtype=np.int64), viz_scene.ReferenceTrack(
        stamp_ns=np.array([_ns(m.header.stamp) for m in refs], dtype=np.int64),
        contact_ref=np.array([m.contact_ref for m in refs], dtype=bool).reshape(-1, 4),
        foot_ref=foot_ref.transpose(0, 2, 1),
        velocity_command=np.array([m.velocity_command for m in refs]).reshape(-1, 3),
    ))


# --- message dicts (encoded with mcap_ros2 from the ros2msg text, so tf2_msgs need not be installed)

def _stamp(ns: int) -> dict:
    return {"sec": int(ns) // 10**9, "nanosec": int(ns) % 10**9}


def _transform(ns: int, parent: str, child: str, translation: np.ndarray, wxyz: np.ndarray) -> dict:
    (x, y, z), (qw, qx, qy, qz) = translation, wxyz
    return {"header": {"stamp": _stamp(ns), "frame_id": parent}, "child_frame_id": child,
            "transform": {"translation": {"x": x, "y": y, "z": z},
                          "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}


def _split(matrices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translations (..., 3) and quaternions (..., 4) of transforms (..., 4, 4)."""
    return matrices[..., :3, 3], robot_model.matrix_quaternion(matrices[..., :3, :3])


def _points(xyz: np.ndarray) -> list[dict]:
    return [{"x": p[0], "y": p[1], "z": p[2]} for p in xyz]


def _rgba(rgb, alpha: float) -> dict:
    return dict(zip("rgba", (*rgb, alpha)))


def _marker(ns: int, frame: str, name: str, kind: int, **fields) -> dict:
    return {"header": {"stamp": _stamp(ns), "frame_id": frame}, "ns": name, "id": 0, "type": kind,
            "action": Marker.ADD, "pose": {"orientation": {"w": 1.0}}, **fields}


def _contact_colours(contact: np.ndarray, alpha: float) -> list[dict]:
    return [_rgba(STANCE_RGB if c else SWING_RGB, alpha) for c in contact]


FOOT_SIZE = 2 * constants.FOOT_RADIUS
ARROW_SCALE = {"x": 0.02, "y": 0.04, "z": 0.05}     # shaft diameter, head diameter, head length [m]


def markers(t: int, ns: int, truth: viz_scene.TruthTrack, scene: viz_scene.Scene) -> dict:
    """The MarkerArray of tick ``t``, stamped ``ns``; the reference's markers once one exists."""
    def size(d):
        return {"x": d, "y": d, "z": d}

    out = [_marker(ns, viz_scene.WORLD_FRAME, "feet", Marker.SPHERE_LIST, scale=size(FOOT_SIZE),
                   points=_points(truth.foot_position[t]), colors=_contact_colours(truth.foot_contact[t], 1.0))]
    if scene.has_reference[t]:
        swing = ~scene.reference_contact[t]
        out += [
            _marker(ns, viz_scene.BASE_YAW_FRAME, "reference_feet", Marker.SPHERE_LIST,
                    scale=size(1.25 * FOOT_SIZE), points=_points(scene.reference_feet[t]),
                    colors=_contact_colours(scene.reference_contact[t], REFERENCE_ALPHA)),
            _marker(ns, viz_scene.BASE_YAW_FRAME, "swing_apex", Marker.LINE_LIST, scale={"x": 0.006},
                    points=_points(scene.swing_apex[t][swing].reshape(-1, 3)),
                    color=_rgba(SWING_RGB, REFERENCE_ALPHA)),
            _marker(ns, viz_scene.BASE_YAW_FRAME, "velocity_command", Marker.ARROW, scale=ARROW_SCALE,
                    points=_points(scene.command_arrow[t]), color=_rgba(COMMAND_RGB, 1.0)),
        ]
    out.append(_marker(ns, viz_scene.BASE_YAW_FRAME, "velocity_actual", Marker.ARROW, scale=ARROW_SCALE,
                       points=_points(scene.actual_arrow[t]), color=_rgba(ACTUAL_RGB, 1.0)))
    return {"markers": out}


def added_messages(tracks: Tracks, description: str, apex: float) -> Iterator[tuple[int, str, dict]]:
    """(playback time, topic, message dict) of everything viz adds, in time order."""
    truth = tracks.truth
    play_ns = viz_scene.playback_times(truth.stamp_ns)
    tree = robot_model.parse_urdf(Path(A1_URDF).read_text())
    scene = viz_scene.build_scene(truth, tracks.reference, apex)
    joints = robot_model.joint_transforms(tree, truth.joint_q)
    # (parent, child, translations (T, 3), quaternions (T, 4)) of each transform /tf sends.
    moving = [(viz_scene.WORLD_FRAME, tree.root, truth.base_position, truth.base_quaternion),
              (viz_scene.WORLD_FRAME, viz_scene.BASE_YAW_FRAME, *_split(scene.base_yaw))]
    moving += [(j.parent, j.child, *_split(joints[j.name])) for j in tree.joints if j.movable]
    start = play_ns[0]
    yield start, topics.ROBOT_DESCRIPTION, {"data": robot_description(description)}
    yield start, topics.TF_STATIC, {"transforms": [
        _transform(start, j.parent, j.child, *_split(j.origin)) for j in tree.fixed_joints]}
    for t, ns in enumerate(play_ns):
        yield ns, topics.TF, {"transforms": [
            _transform(ns, parent, child, xyz[t], wxyz[t]) for parent, child, xyz, wxyz in moving]}
        yield ns, topics.VIZ_MARKERS, markers(t, ns, truth, scene)


def write_viz(source: Path, out: Path, description: str = "primitives") -> dict[str, int]:
    """Copy ``source`` to ``out`` in playback time with the Foxglove topics added; returns the
    number of messages written per added topic."""
    if out.exists() and source.resolve() == out.resolve():
        raise ValueError("the output must be a new file, not the recording itself")
    seen, log_ns = set(), []
    for _, channel, message in RecordStream(source).messages():
        seen.add(channel.topic)
        log_ns.append(message.log_time)
    present = sorted(seen & set(ADDED))
    if present:
        raise ValueError(f"{source} already has {', '.join(present)}: run viz on the recorder's file")
    tracks = read_tracks(source)
    copy_ns = viz_scene.retime(np.array(log_ns, dtype=np.int64), tracks.truth_log_ns,
                               viz_scene.playback_times(tracks.truth.stamp_ns))
    apex = BGSParams().swing_apex   # the scheduler's default: GaitReference does not carry it
    encoders = {name: serialize_dynamic(name, full_definition(name))[name] for name in set(ADDED.values())}

    def added():
        for time, topic, msg in added_messages(tracks, description, apex):
            yield time, topic, None, encoders[ADDED[topic]](msg)

    def copied():   # the same stream again, in the same order: its times are copy_ns
        for time, (schema, channel, message) in zip(copy_ns, RecordStream(source).messages()):
            yield int(time), channel, schema, message.data

    out.parent.mkdir(parents=True, exist_ok=True)
    counts: dict[str, int] = {}
    with open(out, "wb") as file:
        writer = Writer(file, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="lta_bringup.viz")
        schemas, channels = {}, {}
        # Stable merge on time: at equal times the added messages (description, TF) come first.
        for time, channel, schema, data in heapq.merge(added(), copied(), key=lambda item: item[0]):
            topic = channel if isinstance(channel, str) else channel.topic
            if topic not in channels:
                channels[topic] = (_register_added(writer, schemas, topic) if topic in ADDED
                                   else _register_copy(writer, schemas, channel, schema))
            writer.add_message(channels[topic], log_time=time, data=data, publish_time=time,
                               sequence=counts.get(topic, 0))
            counts[topic] = counts.get(topic, 0) + 1
        writer.finish()
    return {topic: counts.get(topic, 0) for topic in ADDED}


def _schema(writer: Writer, schemas: dict, name: str, encoding: str, data: bytes) -> int:
    if name not in schemas:
        schemas[name] = writer.register_schema(name, encoding, data)
    return schemas[name]


def _register_copy(writer: Writer, schemas: dict, channel, schema) -> int:
    schema_id = 0 if schema is None else _schema(writer, schemas, schema.name, schema.encoding, schema.data)
    return writer.register_channel(channel.topic, channel.message_encoding, schema_id, channel.metadata)


def _register_added(writer: Writer, schemas: dict, topic: str) -> int:
    type_name = ADDED[topic]
    schema_id = _schema(writer, schemas, type_name, "ros2msg", full_definition(type_name).encode())
    durability = DurabilityPolicy.TRANSIENT_LOCAL if topic in LATCHED else DurabilityPolicy.VOLATILE
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=durability)
    return writer.register_channel(topic, "cdr", schema_id, {"offered_qos_profiles": qos_yaml([qos])})
