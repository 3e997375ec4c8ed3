"""The paper's metrics and reward terms, checked on hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from lta_policies import metrics, rewards
from lta_sim import constants as C


def test_psi_is_one_at_zero_and_decreases():
    x = np.array([0.0, 0.5, 1.0, 2.0])
    assert metrics.psi(x)[0] == 1.0
    assert np.all(np.diff(metrics.psi(x)) < 0)
    assert metrics.psi(np.array([1.0]))[0] == pytest.approx(1 - np.tanh(1.0))


def test_cost_of_transport_matches_the_formula_and_is_undefined_at_zero_command():
    tau = np.array([[2.0, -1.0] + [0.0] * 10, [1.0] * 12])
    q_dot = np.array([[3.0, 4.0] + [0.0] * 10, [-10.0] * 12])
    v_cmd = np.array([[1.0, 0.0, 0.3], [0.0, 0.0, 0.5]])
    cot = metrics.cost_of_transport(tau, q_dot, v_cmd)
    power = max(2 * 3 + 0.3 * 4, 0) + max(-1 * 4 + 0.3 * 1, 0)  # negative power does not count
    assert cot[0] == pytest.approx(power / (C.TOTAL_MASS * C.GRAVITY * 1.0))
    assert np.isnan(cot[1])


def test_torque_saturation_contact_and_stability_errors():
    tau = np.tile(C.TORQUE_LIMIT * 0.5, (1, 1))
    assert metrics.torque_saturation(tau)[0] == pytest.approx(0.5)
    c = np.array([[1, 1, 0, 0]], bool)
    assert metrics.contact_error(c, np.array([[1, 0, 0, 1]], bool))[0] == pytest.approx(0.5)
    assert metrics.stability_error(np.array([[0.0, 0.0, 1.0]]))[0] == 0.0
    tilted = np.array([[np.sin(0.1), 0.0, np.cos(0.1)]])
    assert metrics.stability_error(tilted)[0] == pytest.approx(2 * np.sin(0.05))


def test_external_work_sums_energy_changes_over_the_gait_cycle():
    work = metrics.ExternalWork(1)
    inertia = np.eye(3)
    totals = []
    for v, z, restart in [(0.0, 0.3, False), (1.0, 0.3, False), (1.0, 0.4, False), (1.0, 0.4, True)]:
        ek, ep = metrics.mechanical_energy(10.0, inertia, np.array([[v, 0, 0]]), np.zeros((1, 3)), np.array([z]))
        totals.append(work.update(ek, ep, np.array([restart]))[0])
    assert totals[0] == 0.0                               # first tick: no change yet
    assert totals[1] == pytest.approx(5.0)                # +0.5 m v^2
    assert totals[2] == pytest.approx(5.0 - 10 * C.GRAVITY * 0.1)  # minus the potential gained
    assert totals[3] == 0.0                               # a new cycle starts the sum afresh


def test_velocity_kernel_scale_pays_the_error_where_it_lies():
    w = rewards.RewardWeights()
    cmd = np.zeros((4, 3))
    off = np.array([[0.0, 0, 0], [0.2, 0, 0], [0.3, 0, 0], [0.4, 0, 0]])
    paper = rewards.velocity_tracking(off, cmd)
    ours = rewards.velocity_tracking(off, cmd, w.velocity_scale)
    assert paper[3] > 0.97                     # the paper's kernel: 0.4 m/s off still earns 97 %
    assert ours[0] == 1.0 and np.all(np.diff(ours) < 0)
    assert ours[1] > 0.9 and ours[3] < 0.3     # scaled: near full at 0.2 m/s, a quarter at 0.4


def test_reward_terms_are_zero_or_best_at_perfect_tracking():
    w = rewards.RewardWeights()
    n = 3
    assert np.all(rewards.velocity_tracking(np.ones((n, 3)), np.ones((n, 3))) == 1.0)
    feet = np.random.default_rng(0).normal(size=(n, 4, 3))
    contact = np.ones((n, 4), bool)
    assert np.all(rewards.gait_tracking(contact, contact, feet, feet) == 0.0)
    flipped = contact.copy()
    flipped[:, 0] = False
    assert np.all(rewards.gait_tracking(flipped, contact, feet, feet) == 1.0)
    zero = np.zeros((n, 12))
    assert np.all(rewards.efficiency(zero, zero, zero, zero, w) == 0.0)
    best = rewards.stability(np.zeros((n, 4, 3)), contact, np.zeros((n, 2)), np.zeros(n), np.zeros(n), np.zeros((n, 4)))
    worse = rewards.stability(np.ones((n, 4, 3)), contact, np.zeros((n, 2)), np.full(n, 0.5), np.zeros(n), np.zeros((n, 4)))
    assert np.all(best == -2.0) and np.all(worse > best)
