"""Foot contact from the normal foot force, with hysteresis and an optional gait prior.

A foot touches down when its force rises above ``force_on`` and lifts off when it falls below
``force_off``; the gap keeps sensor noise from chattering the state. A gait scheduler's
stance probability p, when given, is fused in log-odds form: both thresholds move down by
``prior_shift * logit(p)`` newtons, so a foot scheduled for stance needs less force to count
as touching and a foot scheduled for swing more. This is a one-sensor simplification of the
probabilistic contact fusion of G. Bledt, P. M. Wensing, S. Ingersoll, S. Kim, "Contact Model
Fusion for Event-Based Locomotion in Unstructured Terrains", ICRA 2018.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ContactParams:
    force_on: float = 5.0           # touchdown threshold [N] (Table 4 force noise: 1 N)
    force_off: float = 2.0          # lift-off threshold [N]
    force_full_trust: float = 25.0  # load at which a stance foot is fully trusted [N]
    prior_shift: float = 3.0        # threshold shift per unit log-odds of the gait prior [N]
    prior_clip: float = 0.05        # the prior is clipped to [clip, 1 - clip] [-]
    touchdown_ticks: int = 3        # updates after touchdown until the kinematics is trusted [-]


class ContactDetector:
    """Contact state of the 4 feet of N robots."""

    def __init__(self, num_envs: int, params: ContactParams):
        self.params = params
        self.contact = np.zeros((num_envs, 4), dtype=bool)
        self.stance_ticks = np.zeros((num_envs, 4), dtype=int)   # updates since touchdown

    def reset(self, mask: np.ndarray) -> None:
        self.contact[mask] = False
        self.stance_ticks[mask] = 0

    def update(self, foot_force: np.ndarray, prior: np.ndarray | None = None) -> np.ndarray:
        """New contact state (N, 4) bool from foot forces (N, 4) and stance prior (N, 4) or None."""
        p = self.params
        shift = 0.0
        if prior is not None:
            prob = np.clip(prior, p.prior_clip, 1.0 - p.prior_clip)
            shift = p.prior_shift * np.log(prob / (1.0 - prob))
        self.contact = np.where(
            self.contact, foot_force > p.force_off - shift, foot_force > p.force_on - shift
        )
        self.stance_ticks = np.where(self.contact, self.stance_ticks + 1, 0)
        return self.contact

    def trust(self, foot_force: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """How far (N, 4) in [0, 1] to trust each foot as a fixed stance foot: (height, velocity).

        Both rise with the load. The velocity trust also rises from 0 at touchdown to 1 after
        touchdown_ticks, like the stance-phase trust of MIT Cheetah 3's estimator: a landing
        foot still moves and bounces, while where it landed is already the ground.
        """
        p = self.params
        load = np.clip((foot_force - p.force_off) / (p.force_full_trust - p.force_off), 0.0, 1.0)
        load = np.where(self.contact, load, 0.0)
        settled = np.clip((self.stance_ticks - 1) / max(p.touchdown_ticks, 1), 0.0, 1.0)
        return load, load * settled
