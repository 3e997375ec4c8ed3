"""Forward kinematics from the URDF agree with MuJoCo's; the viewer's URDFs keep the same tree."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pybullet_data
import pytest

from lta_bringup import robot_model as rm
from lta_core import constants as C
from lta_sim.model import A1_URDF, build_model
from lta_sim.terrain import make_terrain

URDF = open(A1_URDF, encoding="utf-8").read()


@pytest.fixture(scope="module")
def tree():
    return rm.parse_urdf(URDF)


def test_the_tree_has_every_link_and_mujocos_joint_order(tree):
    model = build_model(make_terrain("flat", 0))
    assert tree.root == C.URDF_BASE_LINK and len(tree.links) == 22      # the trunk and 21 links
    assert len(tree.fixed_joints) == 9 and set(C.URDF_FOOT_LINKS) <= set(tree.links)
    # qpos[7:] is in this order: the joints after the free joint, as MuJoCo compiled them.
    assert tree.movable_joints == tuple(model.joint(i).name for i in range(1, model.njnt))
    assert set(tree.movable_joints) == set(C.URDF_JOINT_NAMES)
    links = tree.links
    for joint in tree.joints:   # parents come before children
        assert links.index(joint.parent) < links.index(joint.child)


def test_forward_kinematics_match_mujoco_for_random_poses(tree):
    model = build_model(make_terrain("flat", 0))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(7)
    ticks = 8
    q = rng.uniform(C.JOINT_LOWER, C.JOINT_UPPER, (ticks, C.NUM_JOINTS))
    position = rng.uniform(-2.0, 2.0, (ticks, 3))
    quaternion = rng.normal(size=(ticks, 4))
    quaternion /= np.linalg.norm(quaternion, axis=1, keepdims=True)
    poses = rm.link_poses(tree, rm.pose_matrix(position, quaternion), q)
    for t in range(ticks):
        data.qpos[:3], data.qpos[3:7], data.qpos[7:] = position[t], quaternion[t], q[t]
        mujoco.mj_kinematics(model, data)
        for body in range(1, model.nbody):      # MuJoCo kept the trunk and the 12 moving links
            name = model.body(body).name
            np.testing.assert_allclose(poses[name][t, :3, 3], data.xpos[body], atol=1e-12)
            np.testing.assert_allclose(poses[name][t, :3, :3], data.xmat[body].reshape(3, 3), atol=1e-12)
        for leg, toe in zip(C.LEG_NAMES, C.URDF_FOOT_LINKS):    # the toes it merged, by their sites
            np.testing.assert_allclose(poses[toe][t, :3, 3], data.site(f"{leg}_foot").xpos, atol=1e-12)


def test_joint_transform_turns_about_the_axis(tree):
    q = np.zeros((1, 12))
    column = tree.movable_joints.index("FL_upper_joint")
    q[0, column] = math.pi / 2
    transform = rm.joint_transforms(tree, q)["FL_upper_joint"][0]
    # The thigh joint turns about y: the calf's origin (0, 0, -0.2) swings to (-0.2, 0, 0).
    np.testing.assert_allclose(transform[:3, :3] @ [0.0, 0.0, -0.2], [-0.2, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(transform[:3, 3], [0.0, C.THIGH_OFFSET_Y, 0.0])
    with pytest.raises(ValueError, match=r"expected \(T, 12\)"):
        rm.joint_transforms(tree, np.zeros((1, 11)))


def test_rotation_conversions():
    np.testing.assert_allclose(rm.rpy_matrix(math.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(rm.rpy_matrix(0.0, 0.0, math.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    rng = np.random.default_rng(3)
    wxyz = rng.normal(size=(50, 4))
    # Near-half-turns: the trace is about -1 there and a naive formula loses all precision.
    wxyz[:5, 0] = 1e-9
    wxyz /= np.linalg.norm(wxyz, axis=1, keepdims=True)
    back = rm.matrix_quaternion(rm.quaternion_matrix(wxyz))
    np.testing.assert_allclose(back, wxyz * np.sign(wxyz[:, :1]), atol=1e-12)
    np.testing.assert_allclose(rm.quaternion_matrix([0.0, 0.0, 0.0, 1.0]) @ [1, 0, 0], [-1, 0, 0], atol=1e-15)


def test_bad_urdfs_are_named():
    with pytest.raises(ValueError, match="XML error"):
        rm.parse_urdf("<robot>")
    two_roots = '<robot name="r"><link name="a"/><link name="b"/></robot>'
    with pytest.raises(ValueError, match="one root link"):
        rm.parse_urdf(two_roots)
    prismatic = ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="prismatic">'
                 '<parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(ValueError, match="prismatic"):
        rm.parse_urdf(prismatic)


def test_the_primitive_urdf_draws_the_collision_shapes_and_loads(tree):
    text = rm.primitive_urdf(URDF)
    assert "<mesh" not in text
    robot = ET.fromstring(text)
    for link in robot.findall("link"):
        visuals, collisions = link.findall("visual"), link.findall("collision")
        assert len(visuals) == len(collisions)
        for visual, collision in zip(visuals, collisions):
            assert ET.tostring(visual.find("geometry")) == ET.tostring(collision.find("geometry"))
    assert robot.find("link[@name='trunk']/visual/geometry/box").get("size") == "0.267 0.194 0.114"
    same = rm.parse_urdf(text)
    assert [(j.name, j.parent, j.child) for j in same.joints] == [(j.name, j.parent, j.child) for j in tree.joints]
    np.testing.assert_array_equal([j.origin for j in same.joints], [j.origin for j in tree.joints])
    mujoco.MjSpec.from_string(text).compile()     # still a valid URDF


def test_the_package_urdf_names_files_that_exist():
    text = rm.package_urdf(URDF, "a1")
    filenames = [m.get("filename") for m in ET.fromstring(text).iter("mesh")]
    assert len(filenames) == 13 and all(f.startswith("package://a1/meshes/") for f in filenames)
    for filename in filenames:  # with pybullet_data/ as the package path, as the README says
        assert os.path.isfile(os.path.join(pybullet_data.getDataPath(), filename[len("package://"):]))
