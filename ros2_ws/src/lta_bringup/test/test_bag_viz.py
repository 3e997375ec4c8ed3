"""`bag viz` on a real recording: it decodes with both readers, every link reaches `world` at
every stamp, the markers sit where the ground truth has the feet, and the layout's paths resolve.

``data/trot_to_run.mcap`` is 1.5 s of simulated time (12.4-13.9 s of the built-in demo: trot,
then the switch to run) cut from ``python -m lta_bringup.run sim --speed 0``: every topic, as
the recorder wrote it, wall-clock log times and all.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Twist
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message

from lta_bringup import robot_model, viz
from lta_bringup.bag import main
from lta_bringup.msg_definitions import full_definition
from lta_core import constants as C

RECORDING = Path(__file__).parent / "data" / "trot_to_run.mcap"
LAYOUT = Path(__file__).resolve().parents[4] / "docs" / "foxglove" / "lta_layout.json"


@pytest.fixture(scope="module")
def viz_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("viz") / "viz.mcap"
    assert main(["viz", str(RECORDING), "-o", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def decoded(viz_file) -> dict[str, list]:
    """topic -> [(log_time, message)] decoded with mcap-ros2-support."""
    out: dict[str, list] = {}
    with open(viz_file, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, msg in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


def ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def matrix(transform) -> np.ndarray:
    t, r = transform.translation, transform.rotation
    return robot_model.pose_matrix(np.array([t.x, t.y, t.z]), np.array([r.w, r.x, r.y, r.z]))


def test_the_copy_decodes_with_rosbags_too(viz_file):
    from rosbags.highlevel import AnyReader

    with AnyReader([viz_file]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts: dict[str, int] = {}
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    assert {t: types[t] for t in viz.ADDED} == viz.ADDED
    assert counts["/tf"] == counts["/lta/viz/markers"] == counts["/lta/sim/ground_truth"] == 152
    assert counts["/tf_static"] == counts["/robot_description"] == 1


def test_the_tf_definition_needs_no_tf2_msgs_package():
    text = full_definition("tf2_msgs/msg/TFMessage")
    assert text.splitlines()[0] == "geometry_msgs/TransformStamped[] transforms"
    included = set(re.findall(r"^MSG: (\S+)$", text, re.M))
    assert included == {"geometry_msgs/TransformStamped", "std_msgs/Header", "builtin_interfaces/Time",
                        "geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"}


def test_playback_runs_in_simulated_time(decoded):
    times = sorted(t for messages in decoded.values() for t, _ in messages)
    truth = decoded["/lta/sim/ground_truth"]
    assert times[0] == truth[0][0] and times[-1] >= truth[-1][0]
    for log_time, msg in truth:       # the recorder's wall-clock receive times are gone
        assert log_time == ns(msg.header.stamp)
    # 1.5 s simulated in about 0.44 s of wall clock: the copy lasts the simulated time.
    assert (times[-1] - times[0]) / 1e9 == pytest.approx(1.51, abs=0.01)
    for topic in ("/tf", "/lta/viz/markers"):
        for log_time, msg in decoded[topic]:
            stamps = [ns(m.header.stamp) for m in getattr(msg, "transforms", None) or msg.markers]
            assert set(stamps) == {log_time}


def test_every_link_reaches_world_and_the_toes_are_the_true_feet(decoded):
    tree = robot_model.parse_urdf(decoded["/robot_description"][0][1].data)
    static = {t.child_frame_id: (t.header.frame_id, matrix(t.transform))
              for t in decoded["/tf_static"][0][1].transforms}
    truth = {ns(m.header.stamp): m for _, m in decoded["/lta/sim/ground_truth"]}
    for log_time, msg in decoded["/tf"]:
        edges = dict(static)
        edges.update({t.child_frame_id: (t.header.frame_id, matrix(t.transform)) for t in msg.transforms})

        def in_world(frame: str) -> np.ndarray:
            pose = np.eye(4)
            while frame != "world":
                assert frame in edges, f"{frame} does not connect to world at {log_time}"
                parent, transform = edges[frame]
                pose, frame = transform @ pose, parent
            return pose

        poses = {link: in_world(link) for link in tree.links}
        gt = truth[log_time]
        feet = np.array(gt.foot_position).reshape(4, 3)
        for leg, toe in enumerate(C.URDF_FOOT_LINKS):
            np.testing.assert_allclose(poses[toe][:3, 3], feet[leg], atol=1e-9)
        yaw = in_world("base_yaw")
        np.testing.assert_allclose(yaw[:3, 3], poses["trunk"][:3, 3])
        assert yaw[2, 2] == pytest.approx(1.0)


def test_markers_show_the_true_feet_and_the_reference(decoded):
    truth = {ns(m.header.stamp): m for _, m in decoded["/lta/sim/ground_truth"]}
    references = {ns(m.header.stamp): m for _, m in decoded["/lta/gait_reference"]}
    colour = {True: viz.STANCE_RGB, False: viz.SWING_RGB}
    for log_time, msg in decoded["/lta/viz/markers"]:
        by_name = {m.ns: m for m in msg.markers}
        gt = truth[log_time]
        feet = by_name["feet"]
        assert feet.header.frame_id == "world"
        np.testing.assert_allclose([[p.x, p.y, p.z] for p in feet.points], np.reshape(gt.foot_position, (4, 3)))
        for c, contact in zip(feet.colors, gt.foot_contact):
            assert (c.r, c.g, c.b) == pytest.approx(colour[bool(contact)])
        ref = references[log_time]      # lockstep: one reference per tick, same stamp
        refs = by_name["reference_feet"]
        assert refs.header.frame_id == "base_yaw"
        np.testing.assert_allclose([p.x for p in refs.points], ref.foot_x_ref)
        np.testing.assert_allclose([p.z for p in refs.points],
                                   -gt.base_height + C.FOOT_RADIUS + np.asarray(ref.foot_z_ref))
        for c, contact in zip(refs.colors, ref.contact_ref):
            assert (c.r, c.g, c.b) == pytest.approx(colour[bool(contact)]) and c.a < 1
        assert len(by_name["swing_apex"].points) == 2 * (4 - sum(ref.contact_ref))
        command = by_name["velocity_command"].points
        assert command[1].x - command[0].x == pytest.approx(ref.velocity_command[0])


def test_the_robot_description_needs_no_files(decoded):
    text = decoded["/robot_description"][0][1].data
    assert "<mesh" not in text and len(robot_model.parse_urdf(text).links) == 22


def test_the_package_variant_and_bad_inputs(tmp_path, viz_file, capsys):
    out = tmp_path / "package.mcap"
    assert main(["viz", str(RECORDING), "-o", str(out), "--robot-description", "package"]) == 0
    with open(out, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        text = next(reader.iter_decoded_messages(topics=["/robot_description"]))[3].data
    assert text.count("package://a1/meshes/") == 13
    capsys.readouterr()
    assert main(["viz", str(viz_file), "-o", str(tmp_path / "again.mcap")]) == 1
    assert "already has /lta/viz/markers, /robot_description, /tf, /tf_static" in capsys.readouterr().err
    no_truth = tmp_path / "no_truth.mcap"
    with open(no_truth, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        twist = "geometry_msgs/msg/Twist"
        schema = writer.register_schema(twist, "ros2msg", full_definition(twist).encode())
        writer.add_message(writer.register_channel("/cmd_vel", "cdr", schema), 0, serialize_message(Twist()), 0)
        writer.finish()
    assert main(["viz", str(no_truth), "-o", str(tmp_path / "x.mcap")]) == 1
    assert "has no /lta/sim/ground_truth" in capsys.readouterr().err


# --- the shipped layout ------------------------------------------------------------------------

PATH = re.compile(r"^(/[\w/]+)((?:\.\w+|\[\d+\])*)$")


def layout_paths(config) -> list[str]:
    """Every message path of the layout: plot and state-transition series."""
    return [p["value"] for panel in config["configById"].values() for p in panel.get("paths", [])]


def resolve(path: str, decoded: dict[str, list]) -> object:
    """The value a Foxglove message path (topic, fields, [index]) names in the first message."""
    match = PATH.match(path)
    assert match, f"{path}: only /topic.field[index] paths are checked; keep the layout to them"
    topic, rest = match.groups()
    assert topic in decoded, f"{path}: no topic {topic} in the recording"
    value = decoded[topic][0][1]
    for field, index in re.findall(r"\.(\w+)|\[(\d+)\]", rest):
        if field:
            assert hasattr(value, field), f"{path}: {type(value).__name__} has no field {field}"
            value = getattr(value, field)
        else:
            assert int(index) < len(value), f"{path}: index {index} beyond {len(value)}"
            value = value[int(index)]
    assert isinstance(value, (bool, int, float)), f"{path}: not a number but {type(value).__name__}"
    return value


def test_every_layout_path_resolves_in_a_real_recording(decoded):
    config = json.loads(LAYOUT.read_text())
    paths = layout_paths(config)
    assert len(paths) >= 17
    for path in paths:
        resolve(path, decoded)
    three_d = config["configById"]["3D!lta"]
    for topic in three_d["topics"]:
        assert topic in decoded
    tree = robot_model.parse_urdf(decoded["/robot_description"][0][1].data)
    assert three_d["followTf"] in tree.links and three_d["scene"]["meshUpAxis"] == "z_up"
    assert three_d["layers"]["grid"]["frameId"] == "world"
    panels = set(re.findall(r'"([\w ]+![\w]+)"', json.dumps(config["layout"])))
    assert panels == set(config["configById"])


def test_the_path_check_can_fail(decoded):
    with pytest.raises(AssertionError, match="no field"):
        resolve("/lta/gait_reference.velocity", decoded)
    with pytest.raises(AssertionError, match="index 4 beyond"):
        resolve("/lta/sim/ground_truth.foot_contact[4]", decoded)
    with pytest.raises(AssertionError, match="no topic"):
        resolve("/lta/nope.x", decoded)
