"""Raibert footholds and the swing-height profile (lta_bgs.footholds), on hand-computed numbers."""

import numpy as np
import pytest

from lta_bgs import footholds
from lta_bgs.footholds import NOMINAL_FOOT_XY, raibert_offset, smoothstep, swing_height

G = 9.81
WIDE = np.array([1.0, 1.0])      # limits that clip nothing here [m]


def test_nominal_feet_sit_below_the_hips_outboard_by_the_thigh_offset():
    # Hip at (+-0.183, +-0.047) m, thigh joint 0.08505 m further out (a1.urdf).
    np.testing.assert_allclose(NOMINAL_FOOT_XY, [[0.183, 0.13205], [0.183, -0.13205],
                                                 [-0.183, 0.13205], [-0.183, -0.13205]], atol=1e-12)


def raibert_by_hand(v, yaw_rate, cmd, t_stance, z, k):
    """The docstring's formula, one leg at a time: v_hip = v + w x r, v_des = v_cmd + w_cmd x r."""
    out = []
    for rx, ry in NOMINAL_FOOT_XY:
        hip = (v[0] - yaw_rate * ry, v[1] + yaw_rate * rx)
        des = (cmd[0] - cmd[2] * ry, cmd[1] + cmd[2] * rx)
        c = z / (2 * G)
        out.append((hip[0] * t_stance / 2 + k * (hip[0] - des[0]) + c * v[1] * cmd[2],
                    hip[1] * t_stance / 2 + k * (hip[1] - des[1]) - c * v[0] * cmd[2]))
    return np.array(out)


def test_raibert_offset_with_yaw_rates_and_a_gain_matches_the_formula():
    v, yaw_rate, cmd = (0.4, -0.1), 0.5, (0.3, 0.1, 0.2)
    got = raibert_offset(np.array([v]), np.array([yaw_rate]), np.array([cmd]), np.array([0.2]),
                         np.array([0.3]), 0.03, WIDE)
    assert got.shape == (1, 4, 2)
    # FL by hand: v_hip = (0.4 - 0.5 * 0.13205, -0.1 + 0.5 * 0.183) = (0.333975, -0.0085),
    # v_des = (0.3 - 0.2 * 0.13205, 0.1 + 0.2 * 0.183) = (0.27359, 0.1366), z / 2g = 0.0152905:
    # dx = 0.0333975 + 0.03 * 0.060385 - 0.0152905 * 0.1 * 0.2 = 0.0349032
    # dy = -0.00085 - 0.03 * 0.1451 - 0.0152905 * 0.4 * 0.2 = -0.0064262
    np.testing.assert_allclose(got[0, 0], [0.0349032, -0.0064262], atol=1e-7)
    # FR: its hip is on the other side, so the yaw rate adds to its forward speed.
    np.testing.assert_allclose(got[0, 1], [0.0504851, -0.0064262], atol=1e-7)
    np.testing.assert_allclose(got[0], raibert_by_hand(v, yaw_rate, cmd, 0.2, 0.3, 0.03), atol=1e-15)


def test_raibert_offset_rows_are_independent_robots_and_are_clipped_per_axis():
    v = np.array([[0.4, -0.1], [-1.0, 0.6], [5.0, -5.0]])
    yaw = np.array([0.5, -0.8, 0.0])
    cmd = np.array([[0.3, 0.1, 0.2], [-0.5, 0.2, 0.7], [0.0, 0.0, 0.0]])
    t_st = np.array([0.2, 0.15, 0.2])
    z = np.array([0.3, 0.25, 0.3])
    limit = np.array([0.3, 0.2])
    got = raibert_offset(v, yaw, cmd, t_st, z, 0.05, limit)
    for i in range(2):
        np.testing.assert_allclose(got[i], raibert_by_hand(v[i], yaw[i], cmd[i], t_st[i], z[i], 0.05),
                                   atol=1e-15)
    # 5 m/s at 0.2 s stance: dx = 0.5 + 0.05 * 5 = 0.75 -> 0.3, dy = -0.75 -> -0.2.
    np.testing.assert_array_equal(got[2], np.tile([0.3, -0.2], (4, 1)))


def test_a_higher_gain_steps_further_toward_a_speed_error():
    # Moving at 0.5 m/s, asked for 0.2: the gain term k (v - v_des) moves the feet forward.
    args = (np.array([[0.5, 0.0]]), np.array([0.0]), np.array([[0.2, 0.0, 0.0]]),
            np.array([0.2]), np.array([0.3]))
    low, high = raibert_offset(*args, 0.0, WIDE), raibert_offset(*args, 0.1, WIDE)
    np.testing.assert_allclose(low[0, :, 0], 0.05)                # v T_st / 2
    np.testing.assert_allclose(high[0, :, 0], 0.05 + 0.1 * 0.3)   # + k (v - v_des)


def test_smoothstep_values_and_end_slopes():
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(smoothstep(t), [0.0, 0.15625, 0.5, 0.84375, 1.0])
    eps = 1e-6
    assert abs(smoothstep(eps) - smoothstep(0.0)) / eps < 1e-5
    assert abs(smoothstep(1.0) - smoothstep(1.0 - eps)) / eps < 1e-5


def test_swing_height_rises_to_the_apex_mid_swing_and_back():
    s = np.array([0.0, 0.125, 0.25, 0.5, 0.75, 1.0])
    # 1 - |2 s - 1| = 0, 0.25, 0.5, 1, 0.5, 0; smoothstep of those: 0, 0.15625, 0.5, 1, 0.5, 0.
    np.testing.assert_allclose(swing_height(s, 0.08, 0.1), 0.08 * np.array([0, 0.15625, 0.5, 1, 0.5, 0]),
                               atol=1e-15)


def test_swing_height_is_clipped_to_the_limit():
    s = np.array([0.25, 0.5])
    np.testing.assert_allclose(swing_height(s, 0.3, 0.1), [0.1, 0.1])   # 0.15 and 0.3 -> 0.1
    np.testing.assert_allclose(swing_height(s, 0.3, 0.2), [0.15, 0.2])


def test_the_nominal_feet_are_read_only():
    with pytest.raises(ValueError):
        footholds.NOMINAL_FOOT_XY[0, 0] = 0.0
