"""Offline analysis on a synthetic recording whose metrics are known."""

from __future__ import annotations

import json

import numpy as np
import pytest
from lta_msgs.msg import GaitReference, SensorState, SimGroundTruth
from mcap.writer import Writer
from rclpy.serialization import serialize_message

from lta_bgs.gaits import TROT
from lta_bringup.analyze import main
from lta_bringup.msg_definitions import full_definition
from lta_bringup.video import osmesa_problem
from lta_core import constants as C
from lta_core.ros.conversions import stamp, twist_msg

TICKS, DT, SPEED = 200, 0.01, 0.5


def write_walk(path):
    """A robot walking straight at exactly the commanded 0.5 m/s, contacts as referenced. /cmd_vel
    asks for more, as a teleop beyond the scheduler's limits would: the command of a tick is the
    one its GaitReference was built for."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        channels = {}
        for topic, type_name in (("/lta/sim/ground_truth", "lta_msgs/msg/SimGroundTruth"),
                                 ("/lta/sensor_state", "lta_msgs/msg/SensorState"),
                                 ("/lta/gait_reference", "lta_msgs/msg/GaitReference"),
                                 ("/cmd_vel", "geometry_msgs/msg/Twist")):
            schema = writer.register_schema(type_name, "ros2msg", full_definition(type_name).encode())
            channels[topic] = writer.register_channel(topic, "cdr", schema)
        for k in range(TICKS):
            t = k * DT
            contacts = [bool((k // 20 + leg) % 2) for leg in range(4)]
            truth = SimGroundTruth(base_height=0.28, foot_contact=contacts, terrain="flat")
            truth.base_pose.position.x = SPEED * t
            truth.base_pose.orientation.w = 1.0
            truth.base_twist.linear.x = truth.base_linear_velocity_body.x = SPEED
            truth.qpos = [SPEED * t, 0.0, 0.28, 1.0, 0.0, 0.0, 0.0, *C.NOMINAL_Q]
            sensor = SensorState(tau=np.full(12, 2.0), q_dot=np.full(12, 1.0))
            ref = GaitReference(contact_ref=contacts, gait=TROT, phase=np.full(4, (t / 0.4) % 1.0),
                                velocity_command=[SPEED, 0.0, 0.0])
            cmd = twist_msg(SPEED + 1.0, 0.0, 0.0)
            for msg in (truth, sensor, ref):
                msg.header.stamp = stamp(t)
            log_ns = int(t * 1e9) + 1000
            writer.add_message(channels["/cmd_vel"], log_ns - 1, serialize_message(cmd), log_ns - 1)
            for topic, msg in (("/lta/sim/ground_truth", truth), ("/lta/sensor_state", sensor),
                               ("/lta/gait_reference", ref)):
                writer.add_message(channels[topic], log_ns, serialize_message(msg), log_ns)
        writer.finish()


def test_metrics_of_a_perfect_straight_walk(tmp_path, capsys):
    path = tmp_path / "walk.mcap"
    write_walk(path)
    assert main([str(path), "-o", str(tmp_path / "out")]) == 0
    table = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert table["velocity_error"] == pytest.approx(0.0, abs=1e-9)
    assert table["contact_error"] == 0.0 and table["stability_error"] == pytest.approx(0.0, abs=1e-12)
    assert table["distance_m"] == pytest.approx(SPEED * (TICKS - 1) * DT)
    power = 12 * (2.0 * 1.0 + 0.3 * 4.0)
    assert table["cost_of_transport"] == pytest.approx(power / (C.TOTAL_MASS * C.GRAVITY * SPEED))
    assert table["torque_saturation"] == pytest.approx(np.mean(2.0 / C.TORQUE_LIMIT))
    assert table["external_work"] == pytest.approx(0.0, abs=1e-9)  # constant energy
    assert table["falls"] == 0 and table["gait_usage_pct"] == {"trot": 100.0}
    for name in ("velocity_tracking", "gait_timeline", "contact_diagram", "metric_strips"):
        assert (tmp_path / "out" / f"{name}.png").stat().st_size > 1000
    assert "gait usage         trot 100 %" in capsys.readouterr().out


@pytest.mark.skipif(osmesa_problem() is not None, reason="needs libosmesa6 (.ci/run installs it)")
def test_video_renders_headless(tmp_path):
    import os
    import subprocess
    import sys

    path = tmp_path / "walk.mcap"
    write_walk(path)
    env = dict(os.environ, MUJOCO_GL="osmesa")
    result = subprocess.run([sys.executable, "-m", "lta_bringup.analyze", str(path), "-o", str(tmp_path / "out"),
                             "--no-plots", "--video"], env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    import imageio.v2 as imageio

    frames = [frame for frame in imageio.get_reader(str(tmp_path / "out" / "run.mp4"), format="ffmpeg")]
    assert len(frames) == int(TICKS * DT * 30) and frames[0].shape == (360, 480, 3)
    assert frames[0].std() > 5  # a picture, not a blank frame
    # The camera follows the robot, so its speed shows only as the checkered ground passing by:
    # a corner of ground, away from the robot, changes over half a second (0.25 m walked). On an
    # untextured floor it does not change at all.
    corner = np.array([frame[-60:, :100] for frame in frames], dtype=float)
    assert np.abs(corner[15:] - corner[:-15]).mean() > 5
