import dataclasses

import numpy as np

from lta_estimator.contact import ContactDetector, ContactParams

PARAMS = ContactParams(force_on=8.0, force_off=4.0, force_full_trust=24.0, prior_shift=3.0)


def test_hysteresis_between_the_thresholds():
    det = ContactDetector(1, PARAMS)
    forces = [0.0, 6.0, 9.0, 6.0, 5.0, 3.0, 6.0, 9.0]
    expect = [False, False, True, True, True, False, False, True]
    got = [bool(det.update(np.full((1, 4), f))[0, 0]) for f in forces]
    assert got == expect


def test_gait_prior_shifts_the_thresholds():
    det = ContactDetector(1, PARAMS)
    force = np.full((1, 4), 6.0)        # between the thresholds: no touchdown without a prior
    assert not det.update(force).any()
    stance, swing = np.full((1, 4), 0.9), np.full((1, 4), 0.1)
    assert det.update(force, prior=stance).all()   # 8 - 3 ln 9 < 6
    assert det.update(force, prior=np.full((1, 4), 0.5)).all()
    assert not det.update(force, prior=swing).any()  # 4 + 3 ln 9 > 6


def test_trust_ramps_with_load_and_after_touchdown():
    det = ContactDetector(1, dataclasses.replace(PARAMS, touchdown_ticks=2))
    force = np.array([[30.0, 14.0, 2.0, 0.0]])
    det.update(force)
    height, velocity = det.trust(force)
    np.testing.assert_allclose(height, [[1.0, 0.5, 0.0, 0.0]])
    np.testing.assert_allclose(velocity, 0.0)          # a foot that just landed may still move
    det.update(force)
    np.testing.assert_allclose(det.trust(force)[1], [[0.5, 0.25, 0.0, 0.0]])
    det.update(force)
    np.testing.assert_allclose(det.trust(force)[1], [[1.0, 0.5, 0.0, 0.0]])


def test_thresholds_are_strict_and_unshifted_without_a_prior():
    det = ContactDetector(1, PARAMS)
    forces = [7.5, 8.0, 8.5, 4.5, 4.0, 7.9]
    # 7.5 and 8.0 are not above force_on = 8; in contact, 4.5 is above force_off = 4 and 4.0 is not.
    expect = [False, False, True, True, False, False]
    assert [bool(det.update(np.full((1, 4), f))[0, 0]) for f in forces] == expect


def test_a_certain_prior_is_clipped_before_its_log_odds():
    # prior_clip 0.05: a prior of 1 (or 0) shifts the thresholds by 3 ln(0.95 / 0.05) = 8.833 N.
    params = ContactParams(force_on=20.0, force_off=12.0, prior_shift=3.0, prior_clip=0.05)
    stance, swing = np.ones((1, 4)), np.zeros((1, 4))
    forces = np.array([[11.0, 11.5, 28.5, 29.0]])
    det = ContactDetector(1, params)
    np.testing.assert_array_equal(det.update(forces, prior=stance), [[False, True, True, True]])
    det = ContactDetector(1, params)
    np.testing.assert_array_equal(det.update(forces, prior=swing), [[False, False, False, True]])


def test_reset_forgets_the_contact_and_the_time_since_touchdown():
    det = ContactDetector(2, PARAMS)
    loaded = np.full((2, 4), 30.0)
    for _ in range(5):
        det.update(loaded)
    np.testing.assert_allclose(det.trust(loaded)[1], 1.0)
    det.reset(np.array([False, True]))
    np.testing.assert_array_equal(det.contact, [[True] * 4, [False] * 4])
    np.testing.assert_array_equal(det.stance_ticks, [[5] * 4, [0] * 4])
    # Between the thresholds: still in contact for robot 0, not a touchdown for robot 1.
    np.testing.assert_array_equal(det.update(np.full((2, 4), 6.0)), [[True] * 4, [False] * 4])
    det.update(loaded)
    np.testing.assert_allclose(det.trust(loaded)[1], [[1.0] * 4, [0.0] * 4])


def test_every_touchdown_restarts_the_velocity_trust_ramp():
    det = ContactDetector(1, dataclasses.replace(PARAMS, touchdown_ticks=1))
    loaded, air = np.full((1, 4), 30.0), np.zeros((1, 4))
    got = []
    for force in (loaded, loaded, loaded, air, loaded, loaded):
        det.update(force)
        got.append(det.trust(force)[1][0, 0])
    # touchdown_ticks = 1: 0 on the touchdown update, 1 from the next; 0 in the air.
    assert got == [0.0, 1.0, 1.0, 0.0, 0.0, 1.0]


def test_a_foot_kept_in_contact_by_the_prior_below_force_off_has_zero_load_trust():
    det = ContactDetector(1, PARAMS)
    prior = np.full((1, 4), 0.9)                            # shift 3 ln 9 = 6.6 N
    det.update(np.full((1, 4), 10.0), prior)
    force = np.array([[3.0, 1.0, 14.0, 24.0]])              # below, below, half, full
    assert det.update(force, prior).all()
    np.testing.assert_allclose(det.trust(force)[0], [[0.0, 0.0, 0.5, 1.0]])
