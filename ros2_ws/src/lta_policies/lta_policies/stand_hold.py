"""When the stack holds stand instead of walking on: the state estimate was valid in this episode
and is not now (the estimator lost it: non-finite sensors, a divergence, and it restarts itself).

The estimator's start-up window after a reset is not a loss: the estimate is invalid for its
first ticks in every training episode too, and π_L learnt to act on the converging estimate
there, so holding stand then would make the stack differ from the env that trained it (and a
hold there makes the shipped π_L fall: docs/design.md, "Tried in session 8"). While a lost
estimate lasts, the gait selector requests stand and π_L's node holds the nominal stand pose;
both follow this one rule. Pure; one instance per node, reset with each episode.
"""

from __future__ import annotations


class StandHold:
    def __init__(self) -> None:
        self.seen_valid = False

    def new_episode(self) -> None:
        self.seen_valid = False

    def update(self, valid: bool) -> bool:
        """This tick's RobotState.valid in; whether to hold stand on this tick out."""
        hold = self.seen_valid and not valid
        self.seen_valid = self.seen_valid or bool(valid)
        return hold
