import dataclasses
import warnings

import numpy as np
import pytest

from lta_estimator.estimator import STATE_DIM, STATE_LAYOUT, EstimatorParams, StateEstimator
from lta_estimator.kinematics import foot_positions, inverse_kinematics
from lta_estimator.noise import add_sensor_noise
from lta_core.constants import CONTROL_DT, GRAVITY, NOMINAL_BASE_HEIGHT

DT = CONTROL_DT


def _tilt_deg(estimate, truth):
    cos = np.sum(estimate.gravity_body * truth.gravity_body, axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def _run(motion, seconds, seed=0, estimator=None):
    """Run noisy samples of motion through an estimator; per-tick (estimate, truth, diagnostics)."""
    rng = np.random.default_rng(seed)
    estimator = estimator or StateEstimator(len(motion.v), DT)
    out = []
    for k in range(int(round(seconds / DT))):
        sensor, truth = motion.sample(k * DT)
        estimate, diagnostics = estimator.update(add_sensor_noise(sensor, rng))
        out.append((estimate, truth, diagnostics))
    return out


def test_standing_robot_converges_within_half_a_second(motion):
    # Standing, slightly pitched and rolled: the attitude starts from the accelerometer.
    standing = motion(np.zeros((2, 3)), rpy0=[[0.0, 0.0, 0.0], [0.1, -0.15, 0.3]])
    run = _run(standing, seconds=1.5)
    converge = int(EstimatorParams().converge_ticks)
    assert converge * DT <= 0.5
    assert not run[converge - 2][0].valid.any() and run[converge - 1][0].valid.all()
    for estimate, truth, diagnostics in run[converge:]:
        assert np.abs(estimate.v_body).max() < 0.03                       # [m/s]
        assert np.abs(estimate.base_height - truth.height).max() < 0.005  # [m]
        assert np.abs(estimate.base_height - NOMINAL_BASE_HEIGHT).max() < 0.005
        assert _tilt_deg(estimate, truth).max() < 0.5                     # [deg]
        assert estimate.contact.all() and diagnostics.reset_ids.size == 0


def test_moving_base_is_tracked(motion):
    # Base translating over fixed feet, bobbing and swaying: peak speeds 0.2-0.35 m/s.
    moving = motion(
        velocity=[[0.25, 0.0, 0.0], [0.0, -0.15, 0.0], [0.1, 0.05, 0.0]],
        amplitude=[[0.0, 0.0, 0.01], [0.0, 0.0, 0.02], [0.03, 0.02, 0.02]],
        attitude=[[0.0, 0.05, 0.0], [0.05, 0.0, 0.05], [0.05, 0.05, 0.05]],
        feet_time=0.5,
    )
    run = _run(moving, seconds=1.0)[20:]
    v_err = np.array([e.v_body - t.v_body for e, t, _ in run])
    h_err = np.array([e.base_height - t.height for e, t, _ in run])
    tilt = np.array([_tilt_deg(e, t) for e, t, _ in run])
    assert np.sqrt(np.mean(v_err**2, axis=(0, 2))).max() < 0.03    # RMSE per component [m/s]
    assert np.abs(h_err).max() < 0.005                             # [m]
    assert tilt.max() < 1.5                                        # [deg]


def test_falling_base_integrates_the_accelerometer(motion):
    estimator = StateEstimator(1, DT)
    before = _run(motion(np.zeros((1, 3))), seconds=0.6, estimator=estimator)[-1][0]
    sensor, _ = motion(np.zeros((1, 3))).sample(0.0)
    free_fall = dataclasses.replace(
        sensor, accelerometer=np.zeros((1, 3)), foot_force=np.zeros((1, 4))
    )
    for _ in range(20):
        estimate, _ = estimator.update(free_fall)
    assert not estimate.contact.any()
    # No stance foot: the velocity follows the accelerometer alone, 0.2 s of -g (x and y
    # pick up the estimate's small tilt error times that speed).
    np.testing.assert_allclose(
        estimate.v_body[0] - before.v_body[0], [0.0, 0.0, -GRAVITY * 20 * DT], atol=0.01
    )


def test_batched_equals_single_runs_exactly(motion):
    velocities = [[0.2, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]]
    attitudes = [[0.0, 0.05, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 0.1]]
    batch = motion(velocities, attitude=attitudes, feet_time=0.25)
    rng = np.random.default_rng(3)
    samples = [add_sensor_noise(batch.sample(k * DT)[0], rng) for k in range(50)]
    prior = np.tile([0.9, 0.1, 0.5, 0.7], (3, 1))

    batched = StateEstimator(3, DT)
    singles = [StateEstimator(1, DT) for _ in range(3)]
    for sensor in samples:
        together = batched.update(sensor, prior)[0].vector()
        for i, single in enumerate(singles):
            rows = {f.name: getattr(sensor, f.name)[i : i + 1] for f in dataclasses.fields(sensor)}
            alone = single.update(dataclasses.replace(sensor, **rows), prior[i : i + 1])[0]
            np.testing.assert_array_equal(alone.vector()[0], together[i])


def test_vector_follows_the_paper_layout(motion):
    estimate = _run(motion(np.zeros((2, 3))), seconds=0.1)[-1][0]
    vector = estimate.vector()
    assert vector.shape == (2, STATE_DIM) and STATE_DIM == 50
    start = 0
    for name, size in STATE_LAYOUT:
        field = np.asarray(getattr(estimate, name), float).reshape(2, -1)
        np.testing.assert_array_equal(vector[:, start : start + size], field)
        start += size
    assert [name for name, _ in STATE_LAYOUT] == [
        "gravity_body", "q", "omega_body", "q_dot", "v_body", "base_height", "tau", "contact",
    ]


@pytest.mark.parametrize("field, value", [("gyro", np.nan), ("q", np.inf), ("foot_force", -np.inf)])
def test_non_finite_input_is_contained(motion, field, value):
    standing = motion(np.zeros((3, 3)))
    clean = StateEstimator(3, DT)
    hit = StateEstimator(3, DT)
    converge = EstimatorParams().converge_ticks
    for k in range(60 + converge + 1):
        sensor, _ = standing.sample(k * DT)
        expected, _ = clean.update(sensor)
        if k == 60:
            getattr(sensor, field)[1, 0] = value
        estimate, diagnostics = hit.update(sensor)
        assert np.isfinite(estimate.vector()).all() and np.isfinite(estimate.orientation).all()
        # The other robots never notice.
        np.testing.assert_array_equal(estimate.vector()[[0, 2]], expected.vector()[[0, 2]])
        if k == 60:
            assert diagnostics.reset_ids.tolist() == [1]
            assert field in diagnostics.reasons[0]
            assert estimate.valid.tolist() == [True, False, True]
            assert not estimate.contact[1].any()
        elif 60 < k < 60 + converge:
            assert diagnostics.reset_ids.size == 0 and not estimate.valid[1]
    assert estimate.valid.all()   # restarted from the next finite sample and converged again
    np.testing.assert_allclose(estimate.vector()[1], expected.vector()[1], atol=1e-3)


def test_non_finite_filter_state_resets_the_robot(motion):
    estimator = StateEstimator(2, DT)
    sensor, _ = motion(np.zeros((2, 3))).sample(0.0)
    estimator.update(sensor)
    sensor.accelerometer[0] = [1e308, 1e308, 1e308]   # finite, but overflows the filter
    estimate, diagnostics = estimator.update(sensor)
    assert diagnostics.reset_ids.tolist() == [0]
    assert diagnostics.reasons == ("filter state non-finite or out of bounds",)
    assert np.isfinite(estimate.vector()).all() and not estimate.valid[0]


def test_reset_marks_robots_invalid_until_converged(motion):
    standing = motion(np.zeros((2, 3)))
    estimator = StateEstimator(2, DT)
    run = _run(standing, seconds=0.6, estimator=estimator)
    assert run[-1][0].valid.all()
    estimator.reset(np.array([1]))
    estimate, _ = estimator.update(standing.sample(0.0)[0])
    assert estimate.valid.tolist() == [True, False]


def test_the_start_up_window_after_a_reset_is_told_apart_from_a_loss(motion):
    standing = motion(np.zeros((3, 3)))
    estimator = StateEstimator(3, DT)
    converge = EstimatorParams().converge_ticks
    assert not estimator.in_start_up().any()               # no sample yet: lost, not starting
    for k in range(converge + 5):
        sensor, _ = standing.sample(k * DT)
        if k == 0:
            sensor.gyro[1, 0] = np.nan                     # robot 1's first sample is bad
        if k == 10:
            sensor.q[2, 0] = np.inf                        # robot 2 fails in its window
        estimate, _ = estimator.update(sensor)
        starting = estimator.in_start_up()
        assert not (starting & estimate.valid).any()
        if k < converge - 1:
            assert starting[0] and not estimate.valid[0]  # converging from the episode's first sample
        if k >= 10:
            assert not starting[2]                        # a failure is a loss until valid again
        assert not starting[1]                            # a bad first sample too
    assert estimate.valid[0] and not starting.any()
    estimator.reset(np.array([1, 2]))                     # a new episode for 1 and 2
    estimator.update(standing.sample(0.0)[0])
    assert estimator.in_start_up().tolist() == [False, True, True]


def test_a_masked_update_lets_only_the_active_robots_take_the_sample(motion):
    batch = motion([[0.3, 0.0, 0.0], [0.0, 0.2, 0.0], [0.1, 0.0, 0.0]], feet_time=0.25)
    rng = np.random.default_rng(4)
    samples = [add_sensor_noise(batch.sample(k * DT)[0], rng) for k in range(40)]
    masked, plain, twin = (StateEstimator(3, DT) for _ in range(3))
    per_robot = {(id(owner), name) for owner in (masked, masked.attitude, masked.kf, masked.contacts)
                 for name, v in vars(owner).items() if isinstance(v, np.ndarray) and v.shape[:1] == (3,)}
    assert per_robot == {(id(owner), name) for owner, name in masked._filter_state()}
    active = np.array([True, False, True])
    for k, sensor in enumerate(samples):
        if k == 20:   # one extra sample, taken by robots 0 and 2 only (and by the whole twin)
            masked.update(sensor, active=active)
            twin.update(sensor)
        a, b, c = (est.update(sensor)[0].vector() for est in (masked, plain, twin))
    np.testing.assert_array_equal(a[~active], b[~active])
    np.testing.assert_array_equal(a[active], c[active])


def test_an_overflowing_robot_is_reset_without_numpy_warnings(motion):
    # The node logs the diagnostics; numpy's own overflow warnings must not leak around them.
    estimator = StateEstimator(3, DT)
    sensor, _ = motion(np.zeros((3, 3))).sample(0.0)
    estimator.update(sensor)
    sensor.accelerometer[0] = [1e308, 1e308, 1e308]     # overflows the velocity
    sensor.gyro[2] = [1e308, 1e308, 0.0]                # overflows the attitude integration
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        estimate, diagnostics = estimator.update(sensor)
    assert diagnostics.reset_ids.tolist() == [0, 2]
    assert diagnostics.reasons == ("filter state non-finite or out of bounds",) * 2
    assert estimate.valid.tolist() == [False, False, False]   # 1 is still converging
    np.testing.assert_array_equal(estimate.orientation[[0, 2]], [[1.0, 0.0, 0.0, 0.0]] * 2)
    assert np.isfinite(estimate.vector()).all()


def test_a_speed_beyond_the_bound_resets_the_robot_even_at_a_good_height(motion):
    estimator = StateEstimator(2, DT)
    sensor, _ = motion(np.zeros((2, 3))).sample(0.0)
    estimator.update(sensor)
    flight = dataclasses.replace(sensor, foot_force=np.zeros((2, 4)))
    flight.accelerometer[0] = [3000.0, 0.0, GRAVITY]    # 30 m/s in one tick, none of it vertical
    _, diagnostics = estimator.update(flight)
    assert diagnostics.reset_ids.tolist() == [0]


@pytest.mark.parametrize("bounds, resets", [
    (dict(max_speed=0.2), False),                 # standing still: the height is not a speed
    (dict(max_height=0.35), False),
    (dict(max_height=0.2), True),                 # it stands 0.27 m high
])
def test_the_divergence_bounds_are_parameters(motion, bounds, resets):
    standing = motion(np.zeros((1, 3)))
    estimator = StateEstimator(1, DT, EstimatorParams(**bounds))
    reset_ticks = [estimator.update(standing.sample(k * DT)[0])[1].reset_ids.size for k in range(20)]
    assert all(reset_ticks) if resets else not any(reset_ticks)


def test_the_gait_prior_reaches_the_contact_detector_and_nan_means_no_prior(motion):
    # 4 N is between the thresholds (2 and 5 N): only a stance prior makes it a touchdown.
    sensor, _ = motion(np.zeros((2, 3))).sample(0.0)
    sensor.foot_force[:] = 4.0
    estimator = StateEstimator(2, DT)
    prior = np.array([[0.9, np.nan, 0.1, 0.5], [0.9, 0.9, 0.9, 0.9]])
    estimate, _ = estimator.update(sensor, prior)
    np.testing.assert_array_equal(estimate.contact, [[True, False, False, False], [True] * 4])
    estimate, _ = StateEstimator(2, DT).update(sensor)
    assert not estimate.contact.any()


def test_a_masked_update_passes_the_prior_on(motion):
    # The feet stand, lift off, and come down at 4 N (between the thresholds) on the masked
    # update, from which on the prior holds: only the feet it calls stance count a touchdown.
    batch = motion([[0.2, 0.0, 0.0], [0.0, 0.1, 0.0]], feet_time=0.25)
    masked, twin = StateEstimator(2, DT), StateEstimator(2, DT)
    neutral = np.full((2, 4), 0.5)
    prior = np.array([[0.9, 0.1, 0.9, 0.1], [0.1, 0.9, 0.1, 0.9]])
    active = np.array([True, False])
    for k, force in enumerate([30.0, 30.0, 30.0, 0.0, 0.0, 4.0, 4.0, 4.0]):
        sensor = batch.sample(k * DT)[0]
        sensor.foot_force[:] = force
        p = prior if k >= 5 else neutral
        a = masked.update(sensor, p, active=active if k == 5 else None)[0]
        b = twin.update(sensor, p)[0]
        np.testing.assert_array_equal(a.vector()[active], b.vector()[active])
        if k == 4:
            assert not a.contact.any()
        if k == 5:
            np.testing.assert_array_equal(a.contact[0], [True, False, True, False])


def test_omega_is_the_gyro_less_the_learned_bias(motion):
    tilted = motion(np.zeros((2, 3)), attitude=[[0.1, 0.05, 0.0], [0.0, 0.1, 0.1]], feet_time=0.2)
    estimator = StateEstimator(2, DT)
    for k in range(40):
        sensor = tilted.sample(k * DT)[0]
        estimate, _ = estimator.update(sensor)
    assert np.abs(estimator.attitude.bias).min() > 0.0
    np.testing.assert_array_equal(estimate.omega_body, sensor.gyro - estimator.attitude.bias)


def test_the_first_height_comes_from_the_loaded_feet(motion):
    # Robot 0 stands on FL and RR with FR and RL lifted 3 cm and loaded with exactly force_on,
    # which is not above it; robot 1 is in the air with all four feet unloaded (so all four count).
    # Noise-free, so the first estimate is the kinematic height itself.
    standing = motion(np.zeros((2, 3)))
    sensor, truth = standing.sample(0.0)
    feet = foot_positions(sensor.q)
    feet[0, [1, 2], 2] += 0.03
    sensor.q[0] = inverse_kinematics(feet[:1])[0]
    sensor.foot_force[0, [1, 2]] = EstimatorParams().contact.force_on
    sensor.foot_force[1] = 0.0
    estimate, diagnostics = StateEstimator(2, DT).update(sensor)
    assert diagnostics.reset_ids.size == 0
    np.testing.assert_allclose(estimate.base_height, truth.height, atol=5e-5)
    assert estimate.contact.tolist() == [[True, False, False, True], [False] * 4]


def test_reasons_name_every_bad_field(motion):
    sensor, _ = motion(np.zeros((2, 3))).sample(0.0)
    sensor.gyro[1, 2] = np.nan
    sensor.q[1, 5] = np.inf
    _, diagnostics = StateEstimator(2, DT).update(sensor)
    assert diagnostics.reasons == ("non-finite sensor input: gyro, q",)


def test_a_restart_leaves_tilted_moving_robots_alone(motion):
    moving = motion([[0.2, 0.0, 0.0], [0.0, 0.1, 0.0], [0.1, 0.1, 0.0]],
                    attitude=[[0.05, 0.1, 0.0], [0.1, 0.0, 0.05], [0.0, 0.05, 0.1]],
                    rpy0=[[0.1, -0.05, 0.0], [0.0, 0.1, 0.2], [-0.1, 0.0, 0.0]], feet_time=0.2)
    clean, hit = StateEstimator(3, DT), StateEstimator(3, DT)
    for k in range(40):
        sensor, _ = moving.sample(k * DT)
        expected, _ = clean.update(sensor)
        if k == 15:
            sensor.tau[1, 3] = np.nan                     # robot 1 is cleared, restarts at k = 16
        estimate, _ = hit.update(sensor)
        np.testing.assert_array_equal(estimate.vector()[[0, 2]], expected.vector()[[0, 2]])
        np.testing.assert_array_equal(estimate.orientation[[0, 2]], expected.orientation[[0, 2]])
