"""The A1 model: the URDF's masses and limits, the PD actuators, sensors and contacts."""

import copy
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from lta_core import constants as C
from lta_sim.model import A1_URDF, CONTACT_SETS, build_model, model_index, set_pd_gains
from lta_sim.terrain import make_terrain


@pytest.fixture(scope="module")
def model():
    return build_model(make_terrain("flat"))


def test_total_mass_within_1_percent_of_the_urdf_sum(model):
    urdf_sum = sum(float(m.get("value")) for m in ET.parse(A1_URDF).getroot().iter("mass"))
    assert urdf_sum == pytest.approx(C.TOTAL_MASS, abs=1e-9)
    assert model.body_subtreemass[model.body(C.URDF_BASE_LINK).id] == pytest.approx(
        urdf_sum, rel=0.01)


def test_trunk_inertia_constant_is_the_urdf_trunk(model):
    trunk = next(link for link in ET.parse(A1_URDF).getroot().iter("link") if link.get("name") == C.URDF_BASE_LINK)
    i = {k: float(v) for k, v in trunk.find("inertial/inertia").attrib.items()}
    urdf = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])
    assert np.array_equal(C.TRUNK_INERTIA, urdf)
    # MuJoCo keeps the principal moments (the trunk plus the 1 g IMU link merged into it).
    principal = np.sort(np.linalg.eigvalsh(urdf))
    assert np.sort(model.body_inertia[model.body(C.URDF_BASE_LINK).id]) == pytest.approx(principal, rel=0.01)


def test_actuators_are_the_joints_in_constants_order_with_paper_gains(model):
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == list(C.JOINT_NAMES)
    targets = [model.joint(model.actuator_trnid[i, 0]).name for i in range(model.nu)]
    assert targets == list(C.URDF_JOINT_NAMES)
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], C.KP)
    np.testing.assert_array_equal(model.actuator_biasprm[:, :3],
                                  np.tile([0.0, -C.KP, -C.KD], (C.NUM_JOINTS, 1)))
    np.testing.assert_array_equal(model.actuator_forcerange,
                                  np.column_stack([-C.TORQUE_LIMIT, C.TORQUE_LIMIT]))
    assert model.actuator_forcelimited.all()


def test_joint_limits_are_the_urdf_limits(model):
    joints = [model.joint(n) for n in C.URDF_JOINT_NAMES]
    assert all(j.limited[0] for j in joints)
    np.testing.assert_allclose([j.range for j in joints],
                               np.column_stack([C.JOINT_LOWER, C.JOINT_UPPER]))


def test_free_base_imu_and_sensor_layout(model):
    assert model.jnt_type[model.joint("base").id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.site("imu").bodyid[0] == model.body(C.URDF_BASE_LINK).id
    index = model_index(model)
    sizes = {name: s.stop - s.start for name, s in vars(index).items() if isinstance(s, slice)}
    assert sizes == {"gyro": 3, "accelerometer": 3, "tau": 12, "trunk_force": 1, "foot_force": 4,
                     "foot_position": 12, "foot_velocity": 12}
    assert model.opt.timestep == C.PHYSICS_DT


def test_pd_gains_can_be_rewritten_per_model_copy(model):
    other = copy.copy(model)
    set_pd_gains(other, 0.0, C.DAMPING_KD)
    assert np.all(other.actuator_gainprm[:, 0] == 0.0)
    assert np.all(other.actuator_biasprm[:, 2] == -C.DAMPING_KD)
    assert np.all(model.actuator_gainprm[:, 0] == C.KP)      # the original is untouched


@pytest.mark.parametrize("contacts, robot_geoms", [("feet_trunk", 5), ("legs", 13)])
def test_only_the_chosen_geoms_collide_and_only_with_the_terrain(contacts, robot_geoms):
    m = build_model(make_terrain("flat"), contacts=contacts)
    robot = [i for i in range(m.ngeom) if m.geom_bodyid[i] != 0]
    colliding = [i for i in robot if m.geom_contype[i] or m.geom_conaffinity[i]]
    assert len(colliding) == robot_geoms
    terrain = m.geom("terrain").id
    for i in colliding:
        assert m.geom_contype[i] & m.geom_conaffinity[terrain]
        for j in colliding:     # no robot-robot pair
            assert not (m.geom_contype[i] & m.geom_conaffinity[j])
    feet = [i for i in colliding if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_SPHERE]
    assert len(feet) == C.NUM_LEGS
    np.testing.assert_allclose(m.geom_size[feet, 0], C.FOOT_RADIUS)


def test_every_contact_set_builds():
    for contacts in CONTACT_SETS:
        assert build_model(make_terrain("flat"), contacts=contacts).nu == C.NUM_JOINTS
    with pytest.raises(ValueError, match="contact set"):
        build_model(make_terrain("flat"), contacts="none")


def test_render_model_has_the_visual_meshes_and_the_same_physics(model):
    visual = build_model(make_terrain("flat"), render=True)
    assert visual.nmesh == 5        # trunk, hip, thigh, thigh_mirror, calf
    assert visual.nbody == model.nbody and visual.nq == model.nq
    np.testing.assert_allclose(visual.body_mass, model.body_mass)
