"""The velocity-and-height Kalman filter (after MIT Cheetah 3's): prediction by hand, and the
information-form update against the textbook gain form."""

import numpy as np
import pytest

from lta_estimator.velocity_kf import VelocityKF, VelocityKFParams

DT = 0.01
# Not the defaults, and no standard deviation of 1, so that every square shows.
PARAMS = VelocityKFParams(accel_std=2.0, height_walk_std=0.1, foot_velocity_std=0.2,
                          foot_height_std=0.03, swing_inflation=1e4, init_velocity_std=0.3,
                          init_height_std=0.02)


def test_reset_puts_the_masked_robots_at_rest_at_the_height_with_the_initial_covariance():
    kf = VelocityKF(3, DT, PARAMS)
    kf.x[:] = 5.0
    kf.P[:] = 7.0
    kf.reset(np.array([True, False, True]), np.array([0.3, 0.4, 0.25]))
    np.testing.assert_array_equal(kf.x, [[0, 0, 0, 0.3], [5, 5, 5, 5], [0, 0, 0, 0.25]])
    p0 = np.diag([0.09, 0.09, 0.09, 0.0004])                    # 0.3^2 and 0.02^2
    np.testing.assert_allclose(kf.P[[0, 2]], [p0, p0], rtol=1e-12)
    np.testing.assert_array_equal(kf.P[1], 7.0)


def test_prediction_integrates_the_acceleration_by_hand():
    kf = VelocityKF(1, DT, PARAMS)
    kf.reset(np.array([True]), np.array([0.3]))
    a = np.array([[1.0, -2.0, 3.0]])
    kf.predict(a)
    # v = dt a; z = 0.3 + dt v_z(0) + dt^2 / 2 a_z = 0.3 + 0.00015
    np.testing.assert_allclose(kf.x, [[0.01, -0.02, 0.03, 0.30015]], rtol=1e-12)
    kf.predict(a)
    # z = 0.30015 + 0.01 * 0.03 + 0.00015 = 0.3006
    np.testing.assert_allclose(kf.x, [[0.02, -0.04, 0.06, 0.3006]], rtol=1e-12)


def test_prediction_covariance_by_hand():
    # P+ = F P0 F^T + Q, F = I + dt e_z' e_vz^T, Q = accel_std^2 G G^T + height_walk_std^2 dt e_z' e_z'^T
    # with G = [dt I; dt^2/2 e_z^T]. Here dt = 0.01, accel_std^2 = 4, height_walk_std^2 dt = 1e-4:
    #   P_vv = 0.09 + 4e-4, P_vz,z = dt 0.09 + 4 dt^3 / 2 = 9.02e-4,
    #   P_zz = 0.0004 + dt^2 0.09 + 4 dt^4 / 4 + 1e-4 = 0.00050901.
    kf = VelocityKF(1, DT, PARAMS)
    kf.reset(np.array([True]), np.array([0.3]))
    kf.predict(np.zeros((1, 3)))
    expected = np.diag([0.0904, 0.0904, 0.0904, 0.00050901])
    expected[2, 3] = expected[3, 2] = 9.02e-4
    np.testing.assert_allclose(kf.P[0], expected, rtol=1e-12, atol=1e-18)


def gain_form_update(x, P, foot_velocity, foot_height, velocity_trust, height_trust, p):
    """The textbook Kalman update with all 16 measurements stacked, for one robot."""
    floor = 1.0 / p.swing_inflation
    H = np.zeros((16, 4))
    variances = np.empty(16)
    for leg in range(4):
        H[3 * leg:3 * leg + 3, :3] = np.eye(3)
        variances[3 * leg:3 * leg + 3] = p.foot_velocity_std**2 / max(velocity_trust[leg], floor)
        H[12 + leg, 3] = 1.0
        variances[12 + leg] = p.foot_height_std**2 / max(height_trust[leg], floor)
    z = np.concatenate([foot_velocity.ravel(), foot_height])
    S = H @ P @ H.T + np.diag(variances)
    K = P @ H.T @ np.linalg.inv(S)
    return x + K @ (z - H @ x), (np.eye(4) - K @ H) @ P


def prepared_filter(n):
    """A filter after a few predictions, so P has its velocity-height correlation."""
    rng = np.random.default_rng(1)
    kf = VelocityKF(n, DT, PARAMS)
    kf.reset(np.ones(n, dtype=bool), rng.uniform(0.25, 0.32, n))
    for _ in range(5):
        kf.predict(rng.normal(0, 1.0, (n, 3)))
    return kf, rng


@pytest.mark.parametrize("trusts", ["mixed", "flight"])
def test_update_equals_the_gain_form(trusts):
    n = 3
    kf, rng = prepared_filter(n)
    foot_velocity = rng.normal(0.3, 0.2, (n, 4, 3))
    foot_height = rng.normal(0.28, 0.01, (n, 4))
    if trusts == "mixed":
        velocity_trust = np.array([[1.0, 0.3, 0.0, 0.7], [0.0, 0.0, 1.0, 1.0], [0.5, 0.5, 0.5, 0.5]])
        height_trust = np.array([[1.0, 1.0, 0.0, 0.2], [0.1, 0.0, 0.9, 1.0], [1.0, 0.5, 0.5, 0.0]])
    else:   # no foot on the ground: only the swing_inflation floor of each foot pulls
        velocity_trust = height_trust = np.zeros((n, 4))
    x, P = kf.x.copy(), kf.P.copy()
    kf.update(foot_velocity, foot_height, velocity_trust, height_trust)
    for i in range(n):
        x_ref, P_ref = gain_form_update(x[i], P[i], foot_velocity[i], foot_height[i], velocity_trust[i],
                                        height_trust[i], PARAMS)
        # Compared as increments, so that even the tiny pull of untrusted feet is checked.
        np.testing.assert_allclose(kf.x[i] - x[i], x_ref - x[i], rtol=1e-8, atol=1e-15)
        np.testing.assert_allclose(kf.P[i], P_ref, rtol=1e-8, atol=1e-15)
        np.testing.assert_array_equal(kf.P[i], kf.P[i].T)


def test_a_trusted_foot_pulls_the_estimate_most_of_the_way():
    # One foot, full trust: z+ = z + P_zz / (P_zz + sigma^2) (z_meas - z), with P_zz = 0.0004 and
    # sigma^2 = 0.0009 after a reset (no velocity-height correlation yet).
    kf = VelocityKF(1, DT, PARAMS)
    kf.reset(np.array([True]), np.array([0.30]))
    height_trust = np.array([[1.0, 0.0, 0.0, 0.0]])
    kf.update(np.zeros((1, 4, 3)), np.full((1, 4), 0.28), np.zeros((1, 4)), height_trust)
    floor = 1.0 / PARAMS.swing_inflation
    info = (1.0 + 3 * floor) / 0.0009                 # one trusted foot plus three at the floor
    expected = 0.30 + (0.0004 / (1.0 + 0.0004 * info)) * info * (0.28 - 0.30)
    assert kf.x[0, 3] == pytest.approx(expected, rel=1e-12)
    assert kf.x[0, 3] == pytest.approx(0.30 - 0.02 * 0.0004 / 0.0013, rel=1e-3)
    np.testing.assert_allclose(kf.x[0, :3], 0.0, atol=1e-15)
