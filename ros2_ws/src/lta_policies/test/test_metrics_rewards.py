"""The paper's metrics and reward terms, checked on hand-computed cases."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from lta_bgs.gaits import STAND, TROT
from lta_policies import metrics, rewards
from lta_core import constants as C


def test_psi_is_one_at_zero_and_decreases():
    x = np.array([0.0, 0.5, 1.0, 2.0])
    assert metrics.psi(x)[0] == 1.0
    assert np.all(np.diff(metrics.psi(x)) < 0)
    assert metrics.psi(np.array([1.0]))[0] == pytest.approx(1 - np.tanh(1.0))


def test_cost_of_transport_matches_the_formula_and_is_undefined_at_zero_command():
    tau = np.zeros((4, 12))
    q_dot = np.zeros((4, 12))
    tau[0, :2], q_dot[0, :2] = [2.0, -1.0], [3.0, 4.0]     # 2*3 + 0.3*4 = 7.2; -1*4 + 0.3 < 0 -> 0
    tau[1], q_dot[1] = 1.0, 2.0                           # 12 * (2 + 0.3) = 27.6
    tau[2, 0], q_dot[2, 0] = -3.0, 1.0                    # -3 + 2.7 < 0: braking costs nothing
    v_cmd = np.array([[0.3, 0.4, 0.3],                    # |v| = 0.5; omega_z does not count
                      [0.0, 0.0, 0.5],                    # turning in place: CoT undefined
                      [1.0, 0.0, 0.0],
                      [0.0, 0.0, 0.0]])                   # standing without torque: 0 / 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")                    # no divide-by-zero warning either
        cot = metrics.cost_of_transport(tau, q_dot, v_cmd)
    assert cot[0] == pytest.approx(7.2 / (C.TOTAL_MASS * C.GRAVITY * 0.5))
    assert np.isnan(cot[1]) and np.isnan(cot[3])
    assert cot[2] == 0.0
    # P, CoT's numerator, is defined at every command, a zero one included.
    np.testing.assert_allclose(metrics.power(tau, q_dot), [7.2, 27.6, 0.0, 0.0])
    # (N, 2) commands too, and a mass of one's own.
    assert metrics.cost_of_transport(tau[:1], q_dot[:1], v_cmd[:1, :2], mass=10.0)[0] == pytest.approx(
        7.2 / (10.0 * C.GRAVITY * 0.5))


def test_torque_saturation_contact_and_stability_errors():
    tau = np.stack([C.TORQUE_LIMIT * 0.5, -C.TORQUE_LIMIT * np.tile([1.0, 0.5, 0.0], 4)])
    np.testing.assert_allclose(metrics.torque_saturation(tau), [0.5, 0.5])
    tau[1, 0] = 10.0                                      # hip: 10 / 20 instead of 1
    np.testing.assert_allclose(metrics.torque_saturation(tau), [0.5, (1.0 + 3 * 1.5) / 12])
    assert metrics.torque_saturation(tau, tau_limit=np.full(12, 110.0))[1] == pytest.approx(
        np.abs(tau[1]).sum() / 110.0 / 12)
    c = np.array([[1, 1, 0, 0], [1, 1, 1, 1]], bool)
    ref = np.array([[1, 0, 0, 0], [0, 0, 0, 1]])          # one foot off, then three
    np.testing.assert_allclose(metrics.contact_error(c, ref), [0.25, 0.75])
    np.testing.assert_allclose(metrics.contact_error(c.astype(float), ref.astype(bool)), [0.25, 0.75])
    tilted = np.array([[0.0, 0.0, 1.0], [np.sin(0.1), 0.0, np.cos(0.1)], [0.0, -np.sin(0.4), np.cos(0.4)]])
    np.testing.assert_allclose(metrics.stability_error(tilted), [0.0, 2 * np.sin(0.05), 2 * np.sin(0.2)])


def test_cmd_err_sums_the_absolute_error_of_each_axis():
    v, cmd = np.array([[0.4, 0.1, -0.2], [1.0, 0.0, 0.0]]), np.array([[0.5, 0.0, 0.3], [1.0, -0.2, 0.0]])
    np.testing.assert_allclose(metrics.axis_errors(v, cmd), [[0.1, 0.1, 0.5], [0.0, 0.2, 0.0]])
    np.testing.assert_allclose(metrics.cmd_err(v, cmd), [0.7, 0.2])


def test_velocity_error_uses_vx_vy_and_the_yaw_rate():
    v_body = np.array([[0.5, 0.1, -0.3], [1.0, 0.0, 0.7]])   # v_z is not tracked
    omega_z = np.array([0.2, -0.5])
    v_cmd = np.array([[0.4, -0.1, 0.5], [1.0, 0.0, -0.5]])
    # (0.1, 0.2, -0.3) -> sqrt(0.14); (0, 0, 0) -> 0
    np.testing.assert_allclose(metrics.velocity_error(v_body, omega_z, v_cmd), [np.sqrt(0.14), 0.0])


def test_mechanical_energy_counts_lateral_vertical_and_angular_motion():
    inertia = np.array([[0.1, 0.01, 0.0], [0.01, 0.2, 0.02], [0.0, 0.02, 0.3]])
    v_world = np.array([[1.0, 2.0, -0.5], [0.0, 0.0, 0.0]])
    omega = np.array([[1.0, -2.0, 0.5], [0.0, 0.0, 0.0]])
    kinetic, potential = metrics.mechanical_energy(12.0, inertia, v_world, omega, np.array([0.3, 0.25]))
    # 0.5 * 12 * (1 + 4 + 0.25) + 0.5 * w^T I w = 31.5 + 0.5 * 0.895
    np.testing.assert_allclose(kinetic, [31.9475, 0.0])
    np.testing.assert_allclose(potential, [12.0 * C.GRAVITY * 0.3, 12.0 * C.GRAVITY * 0.25])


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


def test_external_work_reset_restarts_only_the_given_robots():
    work = metrics.ExternalWork(2)
    work.update(np.array([1.0, 1.0]), np.array([3.0, 3.0]), np.zeros(2, bool))
    np.testing.assert_allclose(work.update(np.array([4.0, 6.0]), np.array([2.0, 3.0]), np.zeros(2, bool)),
                               [4.0, 5.0])                   # (4 - 1) - (2 - 3), (6 - 1) - 0
    work.reset(np.array([1]))
    # Robot 1 starts afresh: no previous energies, so this tick adds nothing for it.
    np.testing.assert_allclose(work.update(np.array([5.0, 9.0]), np.array([2.0, 1.0]), np.zeros(2, bool)),
                               [5.0, 0.0])
    np.testing.assert_allclose(work.update(np.array([5.0, 10.0]), np.array([2.5, 1.0]), np.zeros(2, bool)),
                               [4.5, 1.0])
    work.reset()
    np.testing.assert_array_equal(work.total, [0.0, 0.0])
    np.testing.assert_array_equal(work.update(np.array([7.0, 8.0]), np.array([1.0, 1.0]), np.zeros(2, bool)),
                                  [0.0, 0.0])


def test_efficiency_by_hand():
    # r_eta = 1e-10 ||q'''||^2 + 1e-3 ||tau||^2 + ||q* - q*_{t-1}|| (inner scales ours).
    w = rewards.RewardWeights()
    jerk, tau, action, last = (np.zeros((2, 12)) for _ in range(4))
    jerk[0, :2] = [1e5, -2e5]                  # 5e10 -> 5
    tau[0, :3] = [10.0, -20.0, 5.0]            # 525 -> 0.525
    tau[1, :2] = [3.0, 4.0]                    # 25 -> 0.025
    action[0, :2], last[0, :2] = [0.5, -0.1], [0.2, 0.3]   # (0.3, -0.4) -> 0.5
    action[1, 4], last[1, 4] = -0.5, 0.5                   # 1.0
    np.testing.assert_allclose(rewards.efficiency(jerk, tau, action, last, w), [6.025, 1.025])
    scaled = rewards.RewardWeights(jerk_scale=2e-10, torque_scale=1e-2, action_rate_scale=3.0)
    np.testing.assert_allclose(rewards.efficiency(jerk, tau, action, last, scaled), [10 + 5.25 + 1.5, 0.25 + 3.0])


def test_velocity_tracking_by_hand():
    # psi(||e||^2) = 1 - tanh(||e||^4): e = (0.4, 0, 0) gives 1 - tanh(0.0256) = 0.97441 unscaled;
    # scaled by 2, ||e / 2||^2 = 0.04 gives 1 - tanh(0.0016) = 0.99840. The second robot is 0.3
    # off in v_y: ||e||^2 = 0.09, or 0.0225 scaled.
    v = np.array([[0.9, 0.1, -0.2], [0.0, 0.0, 0.3]])
    cmd = np.array([[0.5, 0.1, -0.2], [0.0, 0.3, 0.3]])
    np.testing.assert_allclose(rewards.velocity_tracking(v, cmd), [0.9744056, 1 - np.tanh(0.09**2)],
                               rtol=1e-7)
    np.testing.assert_allclose(rewards.velocity_tracking(v, cmd, 2.0), [0.9984000, 1 - np.tanh(0.0225**2)],
                               rtol=1e-7)
    # The linear slope (ours) pays every error: 0.4 and 0.3 off, at 0.5 per m/s.
    np.testing.assert_allclose(rewards.velocity_tracking(v, cmd, 2.0, 0.5),
                               [0.9984000 - 0.2, 1 - np.tanh(0.0225**2) - 0.15], rtol=1e-7)
    # Its 1-norm pays each axis apart: e = (0.3, 0.4, 0) is 0.5 off in the 2-norm and 0.7 in the 1-norm.
    slipping, straight = np.array([[1.3, 0.4, 0.5]]), np.array([[1.0, 0.0, 0.5]])
    kernel = rewards.velocity_tracking(slipping, straight)
    np.testing.assert_allclose(rewards.velocity_tracking(slipping, straight, 1.0, 1.0), kernel - 0.5, rtol=1e-7)
    np.testing.assert_allclose(rewards.velocity_tracking(slipping, straight, 1.0, 1.0, 1), kernel - 0.7, rtol=1e-7)
    with pytest.raises(ValueError, match="linear_norm must be 1 or 2"):
        rewards.velocity_tracking(slipping, straight, 1.0, 1.0, 3)
    far = rewards.velocity_tracking(np.array([[0.7, 0.0, 0.0], [1.5, 0.0, 0.0]]), np.array([[2.5, 0.0, 0.0]] * 2),
                                    0.4, 0.1)
    assert far[1] - far[0] == pytest.approx(0.08)   # 1.8 and 1.0 m/s short: the kernel is 0 for both


def test_gait_tracking_by_hand():
    # r_f = |c_err| + sum_i ||p_i - p_i_ref||^2
    contact = np.array([[1, 1, 0, 0], [1, 0, 1, 0]], bool)
    ref = np.array([[1, 0, 0, 0], [0, 1, 0, 1]], bool)
    feet_ref = np.arange(24, dtype=float).reshape(2, 4, 3) / 10
    feet = feet_ref.copy()
    feet[0, 0] += [0.1, 0.0, 0.0]              # 0.01
    feet[0, 2] += [0.0, 0.2, -0.1]             # 0.05
    feet[1, 3] += [0.3, 0.4, 0.0]              # 0.25
    # one foot off its contact reference, then all four
    np.testing.assert_allclose(rewards.gait_tracking(contact, ref, feet, feet_ref), [1.06, 4.25])
    # With a height scale, only z errors count again: (-0.1 / 0.05)^2 = 4 on the first robot.
    np.testing.assert_allclose(rewards.gait_tracking(contact, ref, feet, feet_ref, height_scale=0.05), [5.06, 4.25])
    feet[1, 1, 2] += 0.1                        # a swing foot 0.1 m below its reference
    np.testing.assert_allclose(rewards.gait_tracking(contact, ref, feet, feet_ref, height_scale=0.1), [2.06, 5.26])


def test_the_swing_height_floor_pays_only_a_shortfall_below_min_of_reference_and_floor():
    contact = np.ones((1, 4), bool)
    feet_ref = np.zeros((1, 4, 3))
    feet_ref[0, :, 2] = [0.09, 0.09, 0.05, 0.0]
    feet = np.zeros((1, 4, 3))
    feet[0, :, 2] = [0.0, 0.03, 0.08, 0.01]
    base = 0.09 ** 2 + 0.06 ** 2 + 0.03 ** 2 + 0.01 ** 2       # r_f's own m^2: 0.0127
    # Targets min(z_ref, 0.05) = 0.05, 0.05, 0.05, 0: shortfalls 0.05, 0.02, 0 (above), 0 (above)
    floored = rewards.gait_tracking(contact, contact, feet, feet_ref, height_scale=0.05, height_floor=0.05)
    np.testing.assert_allclose(floored, [base + 1.0 + 0.16])
    # Two-sided without the floor: (0.09, 0.06, 0.03, 0.01) / 0.05, squared
    np.testing.assert_allclose(rewards.gait_tracking(contact, contact, feet, feet_ref, height_scale=0.05),
                               [base + (0.09 ** 2 + 0.06 ** 2 + 0.03 ** 2 + 0.01 ** 2) / 0.0025])


def test_stability_by_hand():
    # r_stab = sum over stance feet ||p_dot||^2 + ||omega_xy||^2 - psi(tilt^2) - psi(dz^2) + ||q_hip||^2
    foot_velocity = np.zeros((1, 4, 3))
    foot_velocity[0, 0] = [0.1, 0.2, 0.0]      # stance: 0.05
    foot_velocity[0, 1] = [0.3, 0.0, 0.0]      # swing: not a slip
    foot_velocity[0, 2] = [0.0, 0.0, 0.2]      # stance: 0.04
    stance = np.array([[1.0, 0.0, 1.0, 1.0]])
    got = rewards.stability(foot_velocity, stance, np.array([[0.3, -0.4]]), np.array([0.5]), np.array([0.1]),
                            np.array([[0.1, -0.2, 0.3, 0.0]]))
    # 0.09 + 0.25 - (1 - tanh(0.5^4)) - (1 - tanh(0.1^4)) + 0.14
    assert got[0] == pytest.approx(0.48 - (1 - np.tanh(0.0625)) - (1 - np.tanh(1e-4)))
    assert got[0] == pytest.approx(-1.4574813)


def test_metrics_and_rewards_work_over_leading_batch_axes():
    # A (T, N) stack of ticks gives, tick by tick, what each (N,) call gives.
    rng = np.random.default_rng(3)
    T, N = 3, 4
    tau, q_dot = rng.normal(0, 5, (T, N, 12)), rng.normal(0, 5, (T, N, 12))
    v_cmd, v_body = rng.normal(0, 1, (T, N, 3)), rng.normal(0, 1, (T, N, 3))
    omega_z, gravity = rng.normal(0, 1, (T, N)), rng.normal(0, 1, (T, N, 3))
    contact, ref = rng.random((T, N, 4)) > 0.5, rng.random((T, N, 4)) > 0.5
    feet, feet_ref = rng.normal(0, 0.1, (T, N, 4, 3)), rng.normal(0, 0.1, (T, N, 4, 3))
    foot_velocity, omega_xy = rng.normal(0, 0.2, (T, N, 4, 3)), rng.normal(0, 0.3, (T, N, 2))
    tilt, dz, q_hip = rng.normal(0, 0.2, (T, N)), rng.normal(0, 0.05, (T, N)), rng.normal(0, 0.2, (T, N, 4))
    w = rewards.RewardWeights()
    batched = {
        "cot": lambda i: metrics.cost_of_transport(tau[i], q_dot[i], v_cmd[i]),
        "tau%": lambda i: metrics.torque_saturation(tau[i]),
        "c_err": lambda i: metrics.contact_error(contact[i], ref[i]),
        "v_err": lambda i: metrics.velocity_error(v_body[i], omega_z[i], v_cmd[i]),
        "stab_err": lambda i: metrics.stability_error(gravity[i]),
        "r_eta": lambda i: rewards.efficiency(q_dot[i], tau[i], v_body[i], v_cmd[i], w),
        "r_vcmd": lambda i: rewards.velocity_tracking(v_body[i], v_cmd[i], 0.4),
        "r_f": lambda i: rewards.gait_tracking(contact[i], ref[i], feet[i], feet_ref[i]),
        "r_stab": lambda i: rewards.stability(foot_velocity[i], contact[i], omega_xy[i], tilt[i], dz[i], q_hip[i]),
    }
    for name, term in batched.items():
        stacked = term(slice(None))
        assert stacked.shape == (T, N), name
        for t in range(T):
            np.testing.assert_allclose(stacked[t], term(t), rtol=1e-12, err_msg=name)


def test_tick_metrics_of_step_records_sum_w_ext_over_each_gait_cycle():
    from types import SimpleNamespace

    def record(speed: float, height: float, phase: float, v_cmd: float, gait: int = TROT, in_transition=False):
        truth = SimpleNamespace(base_linear_velocity=np.array([[speed, 0.0, 0.0]]),
                                base_angular_velocity=np.zeros((1, 3)), base_height=np.array([height]),
                                foot_contact=np.array([[True, False, False, True]]))
        sensor = SimpleNamespace(tau=np.full((1, 12), 2.0), q_dot=np.full((1, 12), 1.0))
        # The leading leg (FL) wraps; the others, half a cycle on, would wrap elsewhere.
        legs = np.array([[phase, (phase + 0.5) % 1.0, (phase + 0.5) % 1.0, phase]])
        reference = SimpleNamespace(phase=legs, contact_ref=np.array([[True, True, False, True]]),
                                    gait=np.array([gait]), in_transition=np.array([in_transition]))
        return SimpleNamespace(truth=truth, sensor=sensor, reference=reference, v_cmd=np.array([[v_cmd, 0.0, 0.0]]))

    m, g = C.TOTAL_MASS, C.GRAVITY
    ticks = metrics.TickMetrics(np.array([0.1]))
    first = ticks.update(record(1.0, 0.30, 0.2, 0.5))
    assert first["external_work"][0] == 0.0                      # no energy before the first tick
    assert first["contact_error"][0] == pytest.approx(0.25)      # one foot of four off its reference
    assert first["torque_saturation"][0] == pytest.approx(np.mean(2.0 / C.TORQUE_LIMIT))
    np.testing.assert_allclose(first["cot"], metrics.cost_of_transport(np.full((1, 12), 2.0), np.ones((1, 12)),
                                                                       np.array([[0.5, 0.0, 0.0]])))
    # Faster and lower within the cycle: W_ext grows by ΔE_k − ΔE_p.
    second = ticks.update(record(2.0, 0.28, 0.6, 0.5))
    step = 0.5 * m * (4.0 - 1.0) - m * g * (0.28 - 0.30)
    assert second["external_work"][0] == pytest.approx(step)
    # The leading leg's phase wraps (0.6 -> 0.1): a new cycle starts from this tick's change alone.
    third = ticks.update(record(2.0, 0.29, 0.1, 0.0))
    assert third["external_work"][0] == pytest.approx(-m * g * 0.01)
    assert np.isnan(third["cot"][0])                             # CoT is undefined at a zero command
    # The phase holds in a walking gait: still the same cycle, W_ext sums on.
    fourth = ticks.update(record(2.0, 0.30, 0.1, 0.0))
    assert fourth["external_work"][0] == pytest.approx(-m * g * 0.02)
    # Blending into stand: the cycle still runs.
    fifth = ticks.update(record(1.0, 0.30, 0.1, 0.0, gait=STAND, in_transition=True))
    assert fifth["external_work"][0] == pytest.approx(-m * g * 0.02 - 0.5 * m * 3.0)
    # A settled stand has no cycle (its clock holds): each tick is its own, W_ext its change alone.
    sixth = ticks.update(record(0.0, 0.31, 0.1, 0.0, gait=STAND))
    assert sixth["external_work"][0] == pytest.approx(-0.5 * m * 1.0 - m * g * 0.01)
    seventh = ticks.update(record(0.0, 0.31, 0.1, 0.0, gait=STAND))
    assert seventh["external_work"][0] == pytest.approx(0.0)
    # A reset forgets the energies of the robots it names only: the next tick adds nothing there.
    pair = metrics.TickMetrics(np.array([0.1, 0.1]))

    def both(first: tuple, second: tuple):
        one, two = record(*first), record(*second)
        return SimpleNamespace(**{k: SimpleNamespace(**{f: np.concatenate([getattr(getattr(one, k), f),
                                                                             getattr(getattr(two, k), f)])
                                                        for f in vars(getattr(one, k))})
                                  for k in ("truth", "sensor", "reference")},
                               v_cmd=np.concatenate([one.v_cmd, two.v_cmd]))
    pair.update(both((1.0, 0.30, 0.2, 0.5), (1.0, 0.30, 0.2, 0.5)))
    pair.reset(np.array([0]), np.array([0.05]))
    work = pair.update(both((2.0, 0.30, 0.3, 0.5), (2.0, 0.30, 0.3, 0.5)))["external_work"]
    assert work[0] == 0.0 and work[1] == pytest.approx(0.5 * m * 3.0)
