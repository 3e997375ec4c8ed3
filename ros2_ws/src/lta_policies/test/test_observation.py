"""o_L = [beta_L (16), s (50), v_cmd (3)] (Methods, "Locomotion Policy") and the action mapping."""

import numpy as np
import pytest

from lta_estimator.estimator import STATE_LAYOUT
from lta_policies.observation import (
    layout_terms,
    locomotion_observation,
    non_finite_terms,
    observation_dim,
    observation_terms,
    joint_targets,
)
from lta_core import constants as C

S_NAMES = [name for name, _ in STATE_LAYOUT]
# The paper's s: gravity 3, q 12, omega 3, q_dot 12, v 3, z 1, tau 12, c 4.
S_TERMS = [("s.gravity_body", 3), ("s.q", 12), ("s.omega_body", 3), ("s.q_dot", 12), ("s.v_body", 3),
           ("s.base_height", 1), ("s.tau", 12), ("s.contact", 4)]
BETA_TERMS = [("beta_L.c_ref", 4), ("beta_L.p_x", 4), ("beta_L.p_y", 4), ("beta_L.p_z", 4)]


def parts(n=3):
    # Distinct values per column, so that any misplaced block shows.
    beta = 100.0 + np.arange(n * 16, dtype=float).reshape(n, 16)
    state = 1000.0 + np.arange(n * 50, dtype=float).reshape(n, 50)
    v_cmd = -1.0 - np.arange(n * 3, dtype=float).reshape(n, 3)
    return beta, state, v_cmd


def as_slices(terms):
    out, start = [], 0
    for name, size in terms:
        out.append((name, slice(start, start + size)))
        start += size
    return out


def test_dimensions_are_the_papers():
    assert observation_dim("bio") == 69
    assert observation_dim("no_se") == 69
    assert observation_dim("no_beta") == 57


@pytest.mark.parametrize("variant", ["bio", "no_se"])
def test_observation_is_beta_then_state_then_command(variant):
    beta, state, v_cmd = parts()
    obs = locomotion_observation(beta, state, v_cmd, variant)
    assert obs.shape == (3, 69)
    np.testing.assert_array_equal(obs[:, :16], beta)
    np.testing.assert_array_equal(obs[:, 16:66], state)
    np.testing.assert_array_equal(obs[:, 66:], v_cmd)


def test_the_no_beta_ablation_keeps_the_contact_schedule_and_drops_the_foot_references():
    beta, state, v_cmd = parts()
    obs = locomotion_observation(beta, state, v_cmd, "no_beta")
    assert obs.shape == (3, 57)
    np.testing.assert_array_equal(obs, np.concatenate([beta[:, :4], state, v_cmd], axis=1))


def test_terms_name_every_column_in_order():
    assert S_NAMES == [name.split(".")[1] for name, _ in S_TERMS]
    assert observation_terms("bio") == as_slices(BETA_TERMS + S_TERMS + [("v_cmd", 3)])
    assert observation_terms("no_se") == observation_terms("bio")
    assert observation_terms("no_beta") == as_slices(BETA_TERMS[:1] + S_TERMS + [("v_cmd", 3)])
    assert observation_terms("bio")[-1] == ("v_cmd", slice(66, 69))
    assert observation_terms("no_beta")[0] == ("beta_L.c_ref", slice(0, 4))
    assert observation_terms("no_beta")[6] == ("s.base_height", slice(37, 38))


def test_layout_terms_lays_groups_one_after_another():
    groups = [("a", (("x", 2), ("y", 1))), ("", (("z", 3),)), ("b", (("w", 1),))]
    assert layout_terms(groups) == [("a.x", slice(0, 2)), ("a.y", slice(2, 3)), ("z", slice(3, 6)),
                                    ("b.w", slice(6, 7))]
    assert layout_terms([]) == []


def test_non_finite_terms_names_the_term_and_the_first_five_robots():
    n = 8
    obs = np.zeros((n, 69))
    assert non_finite_terms(obs, "bio") == []
    obs[[2, 7], 16 + 30] = np.nan                      # s.v_body is s[30:33]
    obs[:6, 68] = np.inf                               # v_cmd's omega_z, robots 0..5
    obs[[1, 3, 4, 5, 6], 3] = -np.inf                  # beta_L.c_ref, exactly five robots
    assert non_finite_terms(obs, "bio") == [
        "beta_L.c_ref (robots 1, 3, 4, 5, 6)",
        "s.v_body (robots 2, 7)",
        "v_cmd (robots 0, 1, 2, 3, 4, ...)",
    ]
    short = np.zeros((2, 57))
    short[1, 37] = np.nan                              # s.base_height after c_ref alone
    assert non_finite_terms(short, "no_beta") == ["s.base_height (robots 1)"]


def test_joint_targets_scale_the_action_about_the_nominal_pose_and_clip_to_the_limits():
    # q* = 0.8 a + q_nominal (authors' code): hip 0, thigh 0.75, calf -1.5 [rad].
    action = np.zeros((2, 12))
    action[0, :3] = [0.5, 1.0, -0.5]                   # inside the limits
    action[1, :3] = [1.5, -3.0, -2.0]                  # hip 1.2 > 0.803, thigh -1.65 < -1.047, calf -3.1
    action[1, 3:6] = [-1.5, 5.0, 1.0]                  # hip -1.2, thigh 4.75 > 4.189, calf -0.7 > -0.916
    q = joint_targets(action)
    np.testing.assert_allclose(q[0, :3], [0.4, 1.55, -1.9], atol=1e-15)
    np.testing.assert_array_equal(q[0, 3:], C.NOMINAL_Q[3:])
    np.testing.assert_array_equal(q[1, :3], [C.JOINT_UPPER[0], C.JOINT_LOWER[1], C.JOINT_LOWER[2]])
    np.testing.assert_array_equal(q[1, 3:6], [C.JOINT_LOWER[3], C.JOINT_UPPER[4], C.JOINT_UPPER[5]])
    assert abs(C.JOINT_UPPER[0] - 0.8029) < 1e-4 and abs(C.JOINT_LOWER[2] + 2.6965) < 1e-4
