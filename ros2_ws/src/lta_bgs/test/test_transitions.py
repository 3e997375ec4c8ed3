"""The transition formulas (paper, Methods "Bio-inspired Gait Scheduler"), by hand numbers."""

import numpy as np

from lta_bgs import transitions

H = 0.4  # leg length of the authors' code [m]


def test_froude_number():
    assert np.isclose(transitions.froude_number([1.0, 0.0], H), 1.0 / (9.81 * 0.4))
    assert np.isclose(transitions.froude_number([0.6, 0.8], H), 1.0 / (9.81 * 0.4))


def test_cycles():
    assert transitions.transition_cycles(0.0) == 1.0
    assert np.isclose(transitions.transition_cycles(2.0), np.exp(-4.0))


def test_omega_stab_and_resolution():
    assert np.isclose(transitions.omega_stab(0.4, H), 9.81 * 0.16 / 0.4)
    assert np.isclose(transitions.transition_resolution(0.4, 0.3, H), 1 + 16 / 9)   # trot -> run
    assert np.isclose(transitions.transition_resolution(0.3, 0.4, H), 1 + 9 / 16)   # run -> trot
    assert transitions.transition_resolution(0.4, 0.4, H) == 2.0


def test_length_rounds_half_up_is_at_least_one_and_one_with_stand():
    assert transitions.transition_length(0.5, 35.0, False) == 18.0     # not banker's 17.5 -> 18
    assert transitions.transition_length(0.5, 37.0, False) == 19.0     # 18.5 -> 19, not 18
    assert transitions.transition_length(0.001, 35.0, False) == 1.0
    assert transitions.transition_length(1.0, 70.0, True) == 1.0
