"""When the stack holds stand instead of walking on: while RobotState.valid is false.

The estimator node sets it false when its estimate is lost (non-finite sensors or a divergence,
until the filter has converged again, or no finite sample yet, a robot whose sensors are bad from
the first tick included). The start-up window after an episode reset is valid: the robot spawned
at rest, the filters run from the episode's first sample, and π_L acts on that converging
estimate in every training episode too (lta_estimator.node). While it lasts, the gait selector
requests stand and π_L's node holds the nominal stand pose; both follow this one rule. Pure.
"""

from __future__ import annotations


def holds_stand(valid: bool) -> bool:
    """This tick's RobotState.valid in; whether to hold stand on this tick out."""
    return not valid
