"""The viewer's scene arrays on hand-checked inputs: frames, reference feet, arrows, times."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lta_bringup import viz_scene as vs
from lta_core import constants as C


def yaw_pitch_quaternion(yaw: float, pitch: float) -> np.ndarray:
    """w x y z of Rz(yaw) Ry(pitch)."""
    cy, sy, cp, sp = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(pitch / 2), math.sin(pitch / 2)
    return np.array([cy * cp, -sy * sp, cy * sp, sy * cp])


def track(yaw: float, pitch: float = 0.0, velocity=(0.0, 0.0, 0.0), height: float = 0.3) -> vs.TruthTrack:
    return vs.TruthTrack(
        stamp_ns=np.array([10_000_000]), base_position=np.array([[1.0, 2.0, 0.3]]),
        base_quaternion=yaw_pitch_quaternion(yaw, pitch)[None], joint_q=np.zeros((1, 12)),
        base_velocity=np.array([velocity]), base_height=np.array([height]),
        foot_position=np.zeros((1, 4, 3)), foot_contact=np.ones((1, 4), bool))


def test_base_yaw_keeps_the_heading_and_drops_the_tilt():
    truth = track(yaw=math.pi / 2, pitch=0.3)
    assert vs.heading(truth.base_quaternion)[0] == pytest.approx(math.pi / 2)
    pose = vs.base_yaw_pose(truth)[0]
    np.testing.assert_allclose(pose[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-12)   # x forward -> world y
    np.testing.assert_allclose(pose[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=1e-12)   # z stays up
    np.testing.assert_allclose(pose[:3, 3], [1.0, 2.0, 0.3])


def test_reference_feet_sit_on_the_ground_below_the_base_plus_their_height():
    foot_ref = np.zeros((1, 4, 3))
    foot_ref[0, 0] = [0.2, 0.13, 0.05]      # FL in swing, 5 cm up
    feet = vs.reference_feet(foot_ref, np.array([0.3]))[0]
    np.testing.assert_allclose(feet[0], [0.2, 0.13, -0.3 + C.FOOT_RADIUS + 0.05])
    np.testing.assert_allclose(feet[1, 2], -0.3 + C.FOOT_RADIUS)
    posts = vs.swing_apex_posts(foot_ref, np.array([0.3]), apex=0.09)[0]
    np.testing.assert_allclose(posts[0], [[0.2, 0.13, -0.3], [0.2, 0.13, -0.3 + C.FOOT_RADIUS + 0.09]])


def test_velocity_arrows_are_drawn_in_the_base_yaw_frame():
    # Heading +y in the world, moving +y at 0.8 m/s: straight ahead in base_yaw.
    truth = track(yaw=math.pi / 2, velocity=(0.0, 0.8, 0.1))
    command, actual = vs.velocity_arrows(truth, np.array([[0.5, -0.2, 0.4]]))
    np.testing.assert_allclose(command[0], [[0, 0, vs.ARROW_HEIGHT], [0.5, -0.2, vs.ARROW_HEIGHT]])
    np.testing.assert_allclose(actual[0], [[0, 0, vs.ARROW_HEIGHT], [0.8, 0.0, vs.ARROW_HEIGHT]], atol=1e-12)


def test_playback_time_runs_on_across_a_reset():
    stamps = np.array([0, 10, 20, 0, 10, 20]) * 1_000_000
    np.testing.assert_array_equal(vs.playback_times(stamps), np.array([0, 10, 20, 30, 40, 50]) * 1_000_000)
    np.testing.assert_array_equal(vs.playback_times(stamps[:3]), stamps[:3])


def test_retime_maps_receive_times_between_the_known_ticks():
    wall = 1_700_000_000_000_000_000    # a 2023 wall clock: float64 alone would round it by 256 ns
    known_log = wall + np.array([0, 1_000_000, 3_000_000])
    known_time = np.array([0, 10_000_000, 20_000_000])
    out = vs.retime(wall + np.array([-5, 500_000, 2_000_001, 9_000_000]), known_log, known_time)
    np.testing.assert_array_equal(out, [0, 5_000_000, 15_000_005, 20_000_000])


def test_scene_takes_the_latest_reference_and_hides_it_before_the_first():
    truth = vs.TruthTrack(
        stamp_ns=np.array([0, 10, 20]), base_position=np.zeros((3, 3)),
        base_quaternion=np.tile([1.0, 0, 0, 0], (3, 1)), joint_q=np.zeros((3, 12)),
        base_velocity=np.zeros((3, 3)), base_height=np.full(3, 0.3),
        foot_position=np.zeros((3, 4, 3)), foot_contact=np.ones((3, 4), bool))
    contact = np.array([[True, False, True, False]])
    reference = vs.ReferenceTrack(np.array([10]), contact, np.full((1, 4, 3), 0.1), np.array([[0.5, 0, 0]]))
    scene = vs.build_scene(truth, reference, apex=0.09)
    np.testing.assert_array_equal(scene.has_reference, [False, True, True])
    np.testing.assert_array_equal(scene.reference_contact[2], contact[0])
    np.testing.assert_allclose(scene.command_arrow[2, 1], [0.5, 0, vs.ARROW_HEIGHT])
    empty = vs.ReferenceTrack(np.zeros(0, np.int64), np.zeros((0, 4), bool), np.zeros((0, 4, 3)), np.zeros((0, 3)))
    assert not vs.build_scene(truth, empty, apex=0.09).has_reference.any()


def test_scene_matches_references_across_a_reset():
    stamps = np.array([0, 10, 20, 0, 10])
    truth = vs.TruthTrack(
        stamp_ns=stamps, base_position=np.zeros((5, 3)), base_quaternion=np.tile([1.0, 0, 0, 0], (5, 1)),
        joint_q=np.zeros((5, 12)), base_velocity=np.zeros((5, 3)), base_height=np.full(5, 0.3),
        foot_position=np.zeros((5, 4, 3)), foot_contact=np.ones((5, 4), bool))
    command = np.zeros((5, 3))
    command[:, 0] = np.arange(5) / 10       # tells the references apart
    reference = vs.ReferenceTrack(stamps, np.ones((5, 4), bool), np.zeros((5, 4, 3)), command)
    scene = vs.build_scene(truth, reference, apex=0.09)
    np.testing.assert_allclose(scene.command_arrow[:, 1, 0], command[:, 0])
