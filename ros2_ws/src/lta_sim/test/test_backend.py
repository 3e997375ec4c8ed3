"""MujocoBackend: standing, spawning, determinism, batching, the PD law and its limits,
pushes, drops, falls and partial resets. FakeBackend: the same fields and shapes, the PD law."""

import dataclasses

import numpy as np
import pytest

from lta_core import constants as C
from lta_sim.backend import MujocoBackend
from lta_core.backend_interface import Backend, Viewable
from lta_core.ros.testing import FakeBackend

SEC = int(round(1.0 / C.CONTROL_DT))      # control steps per second


def _fields(data):
    return {f.name: getattr(data, f.name) for f in dataclasses.fields(data)}


def _assert_same(a, b):
    for name, value in _fields(a).items():
        np.testing.assert_array_equal(value, getattr(b, name), err_msg=name)


def _random_targets(rng, n):
    return C.NOMINAL_Q + 0.3 * rng.standard_normal((n, C.NUM_JOINTS))


def test_stand_holds_the_measured_height_for_5_s_within_joint_limits():
    """NOMINAL_Q under KP, KD: after settling (1 s) the base stays within 2 cm of
    constants.STAND_BASE_HEIGHT for 5 s; 'settled nominal' is that measured height, because
    this pose sags well below NOMINAL_BASE_HEIGHT (see constants.py)."""
    backend = MujocoBackend()
    _, truth = backend.reset()
    assert truth.base_height[0] == pytest.approx(C.NOMINAL_BASE_HEIGHT, abs=1e-6)
    heights, q = [], []
    for _ in range(6 * SEC):
        sensors, truth = backend.step(C.NOMINAL_Q[None])
        heights.append(truth.base_height[0])
        q.append(sensors.q[0])
        assert not truth.fallen[0]
    settled = np.array(heights[SEC:])
    assert np.abs(settled - C.STAND_BASE_HEIGHT).max() < 0.02
    q = np.array(q)
    assert np.all(q >= C.JOINT_LOWER) and np.all(q <= C.JOINT_UPPER)
    # Standing still: the accelerometer reads about +g, the feet carry the weight.
    assert sensors.accelerometer[0] @ truth.gravity_body[0] == pytest.approx(C.GRAVITY, rel=0.02)
    assert sensors.foot_force[0].sum() == pytest.approx(C.TOTAL_MASS * C.GRAVITY, rel=0.03)
    assert truth.foot_contact[0].all()


@pytest.mark.parametrize("terrain", ["h3", "steps"])
def test_spawn_puts_the_feet_on_the_terrain(terrain):
    backend = MujocoBackend(num_envs=4, terrain=terrain, seed=7)
    xy = np.array([[0.0, 0.0], [1.3, -2.2], [-3.0, 4.0], [0.55, 0.0]])
    _, truth = backend.reset(base_xy=xy, base_yaw=np.array([0.0, 1.0, -2.0, 0.5]))
    feet = truth.foot_position
    gap = feet[..., 2] - C.FOOT_RADIUS - backend.terrain.height(feet[..., 0], feet[..., 1])
    np.testing.assert_allclose(gap.min(axis=1), 0.0, atol=1e-9)   # the lowest foot touches
    assert np.all(gap > -1e-9)                                      # none sinks in
    np.testing.assert_allclose(truth.base_position[:, :2], xy)
    # A clean start: nothing launched or sunk in. (Left standing passively on bumps, the soft
    # PD sags and the robot tips over within a second or so.)
    for _ in range(SEC // 5):
        _, truth = backend.step(np.tile(C.NOMINAL_Q, (4, 1)))
    assert not truth.fallen.any()


def test_same_seed_gives_identical_ground_truth():
    runs = []
    for _ in range(2):
        backend = MujocoBackend(num_envs=2, terrain="h2", seed=11)
        rng = np.random.default_rng(0)
        for _ in range(SEC):
            _, truth = backend.step(_random_targets(rng, 2))
        runs.append(truth)
    _assert_same(*runs)


def test_batch_of_n_equals_n_single_runs():
    n = 3
    xy = np.array([[0.0, 0.0], [0.4, -0.3], [-0.2, 0.5]])
    yaw = np.array([0.0, 0.7, -1.2])
    kp = np.array([C.KP, 0.9 * C.KP, 1.1 * C.KP])
    rng = np.random.default_rng(1)
    targets = [_random_targets(rng, n) for _ in range(SEC // 2)]

    batch = MujocoBackend(num_envs=n, terrain="h1", seed=2, threads=2)
    batch.reset(base_xy=xy, base_yaw=yaw)
    for q in targets:
        batch_out = batch.step(q, kp=kp)
    for i in range(n):
        single = MujocoBackend(num_envs=1, terrain="h1", seed=2)
        single.reset(base_xy=xy[i:i + 1], base_yaw=yaw[i:i + 1])
        for q in targets:
            single_out = single.step(q[i:i + 1], kp=kp[i])
        for b, s in zip(batch_out, single_out):
            for name, value in _fields(s).items():
                np.testing.assert_array_equal(getattr(b, name)[i:i + 1], value, err_msg=name)


def test_torques_follow_the_pd_law_clipped_at_the_effort_limits():
    backend = MujocoBackend(num_envs=2)
    # Targets 2 rad beyond the joint ranges: the joints end on their stops, torque saturated.
    q_target = np.stack([C.JOINT_UPPER + 2.0, C.JOINT_LOWER - 2.0])
    kp = np.array([2 * C.KP, 4 * C.KP])
    saturated = np.zeros(C.NUM_JOINTS, dtype=bool)
    for _ in range(SEC // 2):
        sensors, _ = backend.step(q_target, kp=kp)
        assert np.all(np.abs(sensors.tau) <= C.TORQUE_LIMIT + 1e-9)
        # The data is one instant: tau is the law applied to the q, q_dot returned with it.
        law = kp[:, None] * (q_target - sensors.q) - C.KD * sensors.q_dot
        np.testing.assert_allclose(sensors.tau, np.clip(law, -C.TORQUE_LIMIT, C.TORQUE_LIMIT),
                                   atol=1e-9)
        saturated |= np.isclose(np.abs(sensors.tau), C.TORQUE_LIMIT).any(axis=0)
    assert saturated.all()          # every joint hit its limit at some point


def test_damping_mode_applies_only_damping_and_the_robot_sinks_down():
    backend = MujocoBackend()
    backend.step(C.NOMINAL_Q[None])
    for _ in range(SEC):
        sensors, truth = backend.step(C.NOMINAL_Q[None], kp=0.0, kd=C.DAMPING_KD)
        np.testing.assert_allclose(sensors.tau, -C.DAMPING_KD * sensors.q_dot, atol=1e-9)
    # No stiffness: the legs fold, the trunk ends low, which counts as a fall.
    assert truth.base_height[0] < C.FALL_MIN_BASE_HEIGHT and truth.fallen[0]
    # Gains stay until changed: back to the defaults, tau is the full law again.
    sensors, _ = backend.step(C.NOMINAL_Q[None], kp=C.KP, kd=C.KD)
    np.testing.assert_allclose(
        sensors.tau, np.clip(C.KP * (C.NOMINAL_Q - sensors.q) - C.KD * sensors.q_dot,
                             -C.TORQUE_LIMIT, C.TORQUE_LIMIT), atol=1e-9)


def test_push_sets_the_base_velocity_of_the_chosen_robot_only():
    backend = MujocoBackend(num_envs=2)
    q = np.tile(C.NOMINAL_Q, (2, 1))
    backend.step(q)
    backend.push(np.array([1]), np.array([[1.0, 0.0, 0.0]]))
    _, truth = backend.step(q)
    assert truth.base_linear_velocity[1, 0] > 0.8
    assert abs(truth.base_linear_velocity[0, 0]) < 0.1
    np.testing.assert_allclose(truth.base_linear_velocity_body[1], truth.base_linear_velocity[1],
                               atol=0.05)      # upright, heading 0: the frames agree


def test_lift_then_drop_then_land():
    backend = MujocoBackend()
    backend.set_base_height(np.array([0]), 0.6)
    sensors, truth = backend.step(C.NOMINAL_Q[None])
    assert truth.base_height[0] == pytest.approx(0.6, abs=0.01)
    assert not truth.foot_contact.any() and np.all(sensors.foot_force == 0)
    assert np.linalg.norm(sensors.accelerometer[0]) < 0.5     # free fall reads ~0
    for _ in range(SEC):
        _, truth = backend.step(C.NOMINAL_Q[None])
    assert truth.base_height[0] < 0.35 and truth.foot_contact[0].any()


def test_fall_detection_and_reset_of_a_subset():
    backend = MujocoBackend(num_envs=2)
    q = np.tile(C.NOMINAL_Q, (2, 1))
    _, start = backend.reset()
    backend.push(np.array([0]), np.zeros((1, 3)), angular_velocity=np.array([[20.0, 0.0, 0.0]]))
    tilted = False
    for _ in range(SEC):
        _, truth = backend.step(q)
        tilt = np.arccos(truth.gravity_body[0, 2])
        if truth.base_height[0] > C.FALL_MIN_BASE_HEIGHT:       # high, so fallen by tilt alone
            assert truth.fallen[0] == (tilt > C.FALL_MAX_TILT)
            tilted |= bool(truth.fallen[0])
    assert tilted and truth.fallen[0] and not truth.fallen[1]
    _, after = backend.reset(env_ids=np.array([0]))
    np.testing.assert_array_equal(after.qpos[0], start.qpos[0])
    assert after.time[0] == 0.0 and not after.fallen[0]
    np.testing.assert_array_equal(after.qpos[1], truth.qpos[1])   # robot 1 untouched
    with pytest.raises(ValueError, match="terrain"):
        backend.reset(terrain="h1", env_ids=np.array([0]))


def test_unknown_terrain_and_wrong_target_shape_raise():
    with pytest.raises(ValueError, match="valid terrains"):
        MujocoBackend(terrain="lava")
    with pytest.raises(ValueError, match="q_target"):
        MujocoBackend(num_envs=2).step(C.NOMINAL_Q)


def test_a_fall_is_judged_from_the_ground_under_the_feet_and_the_trunk_touching_it():
    backend = MujocoBackend(num_envs=2, terrain="h3", seed=7)
    terrain = backend.terrain
    row, col = np.unravel_index(np.argmax(terrain.heights), terrain.heights.shape)
    peak_xy = np.array([col, row]) * 2 * terrain.half_size / (terrain.heights.shape[0] - 1) - terrain.half_size
    peak = terrain.height(*peak_xy)
    assert peak == pytest.approx(0.2)
    crouch = np.tile([0.0, 1.2, -2.4], C.NUM_LEGS)    # base about 0.15 m above the feet
    _, truth = backend.reset(base_xy=np.tile(peak_xy, (2, 1)), q=np.stack([C.NOMINAL_Q, crouch]))
    # Standing astride the bump, the base is far less than its standing height above the bump's
    # top, but as high as ever above the ground the feet stand on. Crouched onto the bump, the
    # base is still above FALL_MIN_BASE_HEIGHT, but the trunk rests on the bump: a fall.
    assert truth.base_position[0, 2] - peak < 0.2 and truth.base_height[0] > 0.25
    assert truth.base_height[1] > C.FALL_MIN_BASE_HEIGHT
    assert np.all(np.arccos(truth.gravity_body[:, 2]) < 0.1)
    assert list(truth.fallen) == [False, True]


def test_fake_backend_has_the_same_fields_and_shapes():
    real, fake = MujocoBackend(num_envs=2), FakeBackend(num_envs=2)
    assert isinstance(real, Viewable) and not isinstance(fake, Viewable)
    assert isinstance(fake, Backend) and fake.control_dt == real.control_dt
    q = np.tile(C.NOMINAL_Q, (2, 1))
    for calls in (lambda b: b.reset(), lambda b: b.step(q, kp=np.array([C.KP, 0.0]), kd=C.DAMPING_KD)):
        for a, b in zip(calls(real), calls(fake)):
            assert type(a) is type(b)
            for name, value in _fields(a).items():
                other = getattr(b, name)
                assert (other.shape, other.dtype) == (value.shape, value.dtype), name


def test_fake_backend_follows_the_pd_law_and_keeps_what_it_is_given():
    backend = FakeBackend(num_envs=2)
    q_target = np.stack([C.NOMINAL_Q + 0.2, C.JOINT_LOWER - 2.0])
    kp = np.array([C.KP, 4 * C.KP])
    first = None
    for _ in range(10):
        sensors, truth = backend.step(q_target, kp=kp)
        law = kp[:, None] * (q_target - sensors.q) - C.KD * sensors.q_dot
        np.testing.assert_allclose(sensors.tau, np.clip(law, -C.TORQUE_LIMIT, C.TORQUE_LIMIT), atol=1e-12)
        first = sensors.q.copy() if first is None else first
    assert np.all(np.abs(sensors.q[0] - q_target[0]) < np.abs(first[0] - q_target[0]))  # towards the target
    assert np.isclose(np.abs(sensors.tau[1]), C.TORQUE_LIMIT).any()  # saturated far from it
    assert truth.time[0] == pytest.approx(10 * C.CONTROL_DT)
    np.testing.assert_array_equal(backend.steps[-1][1], np.repeat(kp[:, None], C.NUM_JOINTS, axis=1))
    backend.set_dynamics(np.array([1]), foot_friction=np.array([0.4]), trunk_mass_offset=np.array([-0.5]))
    assert np.isnan(backend.foot_friction[0]) and backend.foot_friction[1] == 0.4
    assert list(backend.trunk_mass_offset) == [0.0, -0.5]
    backend.set_base_height(np.array([0]), 0.05)
    _, truth = backend.reset(env_ids=np.array([1]))
    assert list(truth.fallen) == [True, False] and truth.time[1] == 0.0
    with pytest.raises(ValueError, match="q_target"):
        backend.step(C.NOMINAL_Q)
