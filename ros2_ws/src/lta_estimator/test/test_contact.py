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
