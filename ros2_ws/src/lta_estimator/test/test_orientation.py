"""The attitude filter (Mahony et al. 2008, eq. 32) and its quaternion helpers, by hand numbers."""

import numpy as np

from lta_estimator.orientation import MahonyFilter, OrientationParams, quat_from_up, quat_multiply
from lta_core.constants import GRAVITY
from lta_core.rotations import quat_to_matrix

DT = 0.01
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def axis_angle(axis, angle):
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis, dtype=float)])


def test_hamilton_product():
    i, j, k = np.eye(4)[1:]
    np.testing.assert_array_equal(quat_multiply(i, j), k)
    np.testing.assert_array_equal(quat_multiply(j, i), -k)
    np.testing.assert_array_equal(quat_multiply(j, k), i)
    np.testing.assert_array_equal(quat_multiply(k, i), j)
    # (1 + 2i + 3j + 4k)(5 + 6i + 7j + 8k) = -60 + 12i + 30j + 24k
    np.testing.assert_array_equal(quat_multiply(np.array([1.0, 2, 3, 4]), np.array([5.0, 6, 7, 8])),
                                  [-60.0, 12.0, 30.0, 24.0])


def test_hamilton_product_composes_rotations_over_any_batch_shape():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(2, 3, 4))
    b = rng.normal(size=(2, 3, 4))
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    b /= np.linalg.norm(b, axis=-1, keepdims=True)
    ab = quat_multiply(a, b)
    assert ab.shape == (2, 3, 4)
    np.testing.assert_allclose(quat_to_matrix(ab), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)
    for n in range(2):
        np.testing.assert_array_equal(ab[n], quat_multiply(a[n], b[n]))


def test_quat_from_up_roll_pitch_and_both():
    roll, pitch = 0.3, -0.2
    # Body rolled by r sees the world up at (0, sin r, cos r); pitched by p at (-sin p, 0, cos p).
    np.testing.assert_allclose(quat_from_up(np.array([[0.0, np.sin(roll), np.cos(roll)]])),
                               [axis_angle([1, 0, 0], roll)], atol=1e-15)
    np.testing.assert_allclose(quat_from_up(np.array([[-np.sin(pitch), 0.0, np.cos(pitch)]])),
                               [axis_angle([0, 1, 0], pitch)], atol=1e-15)
    np.testing.assert_array_equal(quat_from_up(np.array([[0.0, 0.0, 1.0]])), [IDENTITY])
    # Both: R = R_y(pitch) R_x(roll), zero yaw; the last row of R is the up vector.
    both = quat_multiply(axis_angle([0, 1, 0], pitch), axis_angle([1, 0, 0], roll))
    up = quat_to_matrix(both)[2]
    got = quat_from_up(np.array([up, 2.5 * up]))            # the length of up does not matter
    np.testing.assert_allclose(got, [both, both], atol=1e-15)
    np.testing.assert_allclose(quat_to_matrix(got)[:, 2, :], [up, up], atol=1e-15)


def test_a_new_filter_is_upright_and_reset_starts_level_with_the_accelerometer():
    f = MahonyFilter(4, DT, OrientationParams())
    np.testing.assert_array_equal(f.quaternion, np.tile(IDENTITY, (4, 1)))
    np.testing.assert_array_equal(f.up_body(), np.tile([0.0, 0.0, 1.0], (4, 1)))
    tilt = np.array([-np.sin(0.2), 0.0, np.cos(0.2)])
    accel = np.array([1.1 * GRAVITY * tilt,          # 10 % off g: still usable
                      np.zeros(3),                   # free fall: starts upright
                      2.0 * GRAVITY * tilt,          # thrown: starts upright
                      GRAVITY * tilt])               # not in the mask: untouched
    f.bias[:] = 0.05
    f.reset(np.array([True, True, True, False]), accel)
    np.testing.assert_allclose(f.quaternion[0], axis_angle([0, 1, 0], 0.2), atol=1e-15)
    np.testing.assert_array_equal(f.quaternion[1:], np.tile(IDENTITY, (3, 1)))
    np.testing.assert_array_equal(f.bias[:3], 0.0)
    np.testing.assert_array_equal(f.bias[3], 0.05)


def test_a_constant_rate_is_integrated_exactly():
    f = MahonyFilter(1, DT, OrientationParams())
    up = np.array([[0.0, 0.0, GRAVITY]])                 # level: no correction
    omega = f.update(np.array([[0.0, 0.0, 50.0]]), up)   # 0.5 rad about z in one period
    np.testing.assert_array_equal(omega, [[0.0, 0.0, 50.0]])
    np.testing.assert_allclose(f.quaternion, [[np.cos(0.25), 0.0, 0.0, np.sin(0.25)]], atol=1e-15)
    f.update(np.array([[0.0, 0.0, 50.0]]), up)
    np.testing.assert_allclose(f.quaternion, [[np.cos(0.5), 0.0, 0.0, np.sin(0.5)]], atol=1e-15)


def test_one_correction_step_by_hand():
    # Level filter, no gyro; f = 1.15 g along (sin a, 0, cos a), a = 0.1: the body is pitched
    # by -a. Gain weight 1 - 0.15 / 0.3 = 0.5; w_mes = 0.5 (f/|f| x e_z) = (0, -0.5 sin a, 0).
    p = OrientationParams()
    f = MahonyFilter(1, DT, p)
    a = 0.1
    accel = np.array([[1.15 * GRAVITY * np.sin(a), 0.0, 1.15 * GRAVITY * np.cos(a)]])
    omega = f.update(np.zeros((1, 3)), accel)
    np.testing.assert_array_equal(omega, 0.0)
    w_mes_y = -0.5 * np.sin(a)                                   # -0.0499167
    np.testing.assert_allclose(f.bias, [[0.0, -p.ki * DT * w_mes_y, 0.0]], rtol=1e-12)   # +9.98e-6
    half_angle = 0.5 * DT * p.kp * w_mes_y                       # -4.99167e-5
    np.testing.assert_allclose(f.quaternion, [[np.cos(half_angle), 0.0, np.sin(half_angle), 0.0]],
                               rtol=1e-12, atol=1e-18)
    assert abs(f.quaternion[0, 2] + 4.99167e-5) < 1e-9
    # The next update returns the gyro less the bias just learned.
    gyro = np.array([[0.01, 0.02, 0.03]])
    bias = f.bias.copy()
    np.testing.assert_array_equal(f.update(gyro, accel), gyro - bias)


def test_a_specific_force_far_from_g_is_ignored():
    # |f| = 2 g: the weight 1 - |2 - 1| / 0.3 is below 0 and clipped to 0, so only the gyro counts.
    f = MahonyFilter(1, DT, OrientationParams())
    accel = 2.0 * GRAVITY * np.array([[np.sin(0.3), 0.0, np.cos(0.3)]])
    f.update(np.array([[0.3, 0.0, 0.0]]), accel)
    np.testing.assert_allclose(f.quaternion, [axis_angle([1, 0, 0], 0.3 * DT)], atol=1e-15)
    np.testing.assert_array_equal(f.bias, 0.0)


def test_the_gyro_bias_is_clipped_to_its_limit_both_ways():
    p = OrientationParams(ki=100.0)
    f = MahonyFilter(2, DT, p)
    a = 0.3
    accel = GRAVITY * np.array([[np.sin(a), 0.0, np.cos(a)], [-np.sin(a), 0.0, np.cos(a)]])
    f.update(np.zeros((2, 3)), accel)
    # Unclipped the step would be ki dt sin a = 0.2955 rad/s; the limit is 0.1.
    np.testing.assert_array_equal(f.bias, [[0.0, p.bias_limit, 0.0], [0.0, -p.bias_limit, 0.0]])


def test_the_filter_converges_to_a_constant_tilt():
    # Proportional only: the tilt error decays as exp(-kp t), 0.2 rad to 1e-6 in 6 s at kp = 2.
    f = MahonyFilter(1, DT, OrientationParams(kp=2.0, ki=0.0))
    up = np.array([0.0, np.sin(0.2), np.cos(0.2)])           # rolled by 0.2 rad
    for _ in range(600):
        f.update(np.zeros((1, 3)), GRAVITY * up[None])
    np.testing.assert_allclose(f.up_body()[0], up, atol=1e-5)
