"""Gait-transition formulas of the bio-inspired gait scheduler (paper, Methods, "Bio-inspired Gait
Scheduler"; the authors' deployment code for how they become ticks, DESIGN section 7).

All functions are pure and work elementwise on arrays or scalars.
"""

from __future__ import annotations

import numpy as np
from lta_core import constants


def froude_number(v_xy, leg_length: float):
    """Fr = |v|^2 / (g h) of a horizontal speed v [m/s] (rows of (..., 2)) and leg length h [m]."""
    v_xy = np.asarray(v_xy, dtype=float)
    return np.sum(v_xy * v_xy, axis=-1) / (constants.GRAVITY * leg_length)


def transition_cycles(froude):
    """C = exp(-2 Fr): gait cycles a transition lasts (paper eq. for C); about 0 at Fr >= 2."""
    return np.exp(-2.0 * np.asarray(froude, dtype=float))


def omega_stab(period, leg_length: float):
    """Omega_stab = g / (h f^2) with stride frequency f = 1 / T: a gait's inherent stability.

    The paper defines f as the gait frequency; the authors' code uses 1 / (T d) instead.
    """
    return constants.GRAVITY * np.asarray(period, dtype=float) ** 2 / leg_length


def transition_resolution(period, period_next, leg_length: float):
    """delta = 1 + Omega_stab / Omega_stab_next (paper eq. bgsresolution): progress per tick.

    Leaving a slow (more stable) gait for a fast one gives a large delta, a quick transition;
    the reverse is smoother, as in animals (run -> trot is slower than trot -> run).
    """
    return 1.0 + omega_stab(period, leg_length) / omega_stab(period_next, leg_length)


def transition_length(cycles, mean_cycle_ticks, involves_stand):
    """B: ticks of progress a transition needs, round(C * mean cycle length in ticks), at least 1.

    One tick when either gait is stand (authors' code). Rounds halves up, like their C++ round.
    """
    ticks = np.floor(np.asarray(cycles) * np.asarray(mean_cycle_ticks) + 0.5)
    return np.where(involves_stand, 1.0, np.maximum(ticks, 1.0))
