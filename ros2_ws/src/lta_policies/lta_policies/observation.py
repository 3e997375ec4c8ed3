"""o_L, the locomotion policy's observation: one definition for the training env and the node.

o_L = [β_L (16), s (50), v_cmd (3)] ∈ R^69 (Methods, "Locomotion Policy"); the ``no_beta``
ablation drops β_L (53 values).
"""

from __future__ import annotations

import numpy as np

from lta_sim import constants as C

BETA_L_DIM, STATE_DIM, COMMAND_DIM = 16, 50, 3
# The paper's π_L and its two ablations: without β_L, and with simulator truth for s.
VARIANTS = ("bio", "no_beta", "no_se")


def observation_dim(variant: str) -> int:
    return STATE_DIM + COMMAND_DIM + (0 if variant == "no_beta" else BETA_L_DIM)


def locomotion_observation(beta_l: np.ndarray, state: np.ndarray, v_cmd: np.ndarray, variant: str) -> np.ndarray:
    """(N, 16), (N, 50), (N, 3) -> (N, 69) (or (N, 53) for ``no_beta``)."""
    parts = [state, v_cmd] if variant == "no_beta" else [beta_l, state, v_cmd]
    return np.concatenate(parts, axis=1)


def joint_targets(action: np.ndarray) -> np.ndarray:
    """q* = 0.8 a + q_nominal (authors' code), clipped to the joint limits."""
    return np.clip(C.ACTION_SCALE * action + C.NOMINAL_Q, C.JOINT_LOWER, C.JOINT_UPPER)
