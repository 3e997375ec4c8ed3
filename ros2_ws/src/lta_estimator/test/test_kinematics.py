import mujoco
import numpy as np

from lta_estimator.kinematics import (
    foot_positions,
    foot_velocities,
    forward_kinematics,
    inverse_kinematics,
)
from lta_core.constants import (
    FOOT_RADIUS,
    HIP_POSITIONS,
    LEG_NAMES,
    LEG_SIDE,
    NOMINAL_BASE_HEIGHT,
    NOMINAL_Q,
    THIGH_OFFSET_Y,
    URDF_JOINT_NAMES,
)
from lta_sim.model import A1_URDF

RNG = np.random.default_rng(0)
Q = NOMINAL_Q + 0.3 * RNG.standard_normal((8, 12))


def test_nominal_pose_puts_the_feet_straight_below_the_thigh_joints():
    feet = foot_positions(NOMINAL_Q[None])[0]
    np.testing.assert_allclose(feet[:, 0], HIP_POSITIONS[:, 0], atol=1e-12)
    outward = HIP_POSITIONS[:, 1] + LEG_SIDE * THIGH_OFFSET_Y
    np.testing.assert_allclose(feet[:, 1], outward, atol=1e-12)
    np.testing.assert_allclose(feet[:, 2], -(NOMINAL_BASE_HEIGHT - FOOT_RADIUS), atol=1e-12)
    assert abs(feet[0, 2] + 0.2927) < 1e-3


def test_positive_thigh_angle_moves_the_foot_backward():
    q = np.tile(NOMINAL_Q, (1, 1))
    q[0, 1] += 0.1
    assert foot_positions(q)[0, 0, 0] < foot_positions(NOMINAL_Q[None])[0, 0, 0]


def test_matches_the_urdf_through_mujoco():
    model = mujoco.MjModel.from_xml_path(A1_URDF)
    data = mujoco.MjData(model)
    for q in Q[:3]:
        for j, name in enumerate(URDF_JOINT_NAMES):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q[j]
        mujoco.mj_kinematics(model, data)
        # The fixed toe joint is merged into the calf body, 0.2 m down its z axis.
        calves = [model.body(f"{leg}_lower").id for leg in LEG_NAMES]
        urdf = data.xpos[calves] + data.xmat[calves].reshape(-1, 3, 3) @ np.array([0.0, 0.0, -0.2])
        np.testing.assert_allclose(foot_positions(q[None])[0], urdf, atol=1e-9)


def test_jacobian_matches_finite_differences():
    _, jac = forward_kinematics(Q)
    eps = 1e-6
    for j in range(12):
        dq = np.zeros(12)
        dq[j] = eps
        column = (foot_positions(Q + dq) - foot_positions(Q - dq)) / (2 * eps)
        leg, joint = divmod(j, 3)
        np.testing.assert_allclose(column[:, leg], jac[:, leg, :, joint], atol=1e-8)
        others = np.delete(column, leg, axis=1)
        np.testing.assert_allclose(others, 0.0, atol=1e-12)


def test_foot_velocity_is_jacobian_times_joint_rate():
    q_dot = RNG.standard_normal((8, 12))
    eps = 1e-6
    numeric = (foot_positions(Q + eps * q_dot) - foot_positions(Q - eps * q_dot)) / (2 * eps)
    np.testing.assert_allclose(foot_velocities(Q, q_dot), numeric, atol=1e-8)


def test_inverse_kinematics_round_trips():
    np.testing.assert_allclose(inverse_kinematics(foot_positions(Q)), Q, atol=1e-10)


def test_inverse_kinematics_returns_the_hip_angle_in_minus_pi_to_pi():
    # A hip rolled past -pi/2 puts the foot where the raw arctan2 difference exceeds pi.
    q = np.tile(NOMINAL_Q, (3, 1))
    q[:, 0::3] = np.array([[-2.0], [-1.5], [2.5]])
    np.testing.assert_allclose(inverse_kinematics(foot_positions(q)), q, atol=1e-10)


def test_an_unreachable_foot_gets_a_straight_leg_pointing_at_it():
    thigh = HIP_POSITIONS + np.stack([np.zeros(4), LEG_SIDE * THIGH_OFFSET_Y, np.zeros(4)], axis=1)
    reach = np.array([0.3, 0.0, -0.8])                     # 0.854 m away; the leg is 0.4 m
    q = inverse_kinematics((thigh + reach)[None])
    np.testing.assert_array_equal(q[0, 2::3], 0.0)         # knee straight
    np.testing.assert_allclose(q[0, 0::3], 0.0, atol=1e-12)
    np.testing.assert_allclose(q[0, 1::3], -np.arctan2(0.3, 0.8), atol=1e-12)
    leg = foot_positions(q)[0] - thigh
    np.testing.assert_allclose(leg, np.tile(0.4 * reach / np.linalg.norm(reach), (4, 1)), atol=1e-12)
