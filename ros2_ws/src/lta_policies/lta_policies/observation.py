"""o_L, the locomotion policy's observation: one definition for the training env and the node.

o_L = [β_L (16), s (50), v_cmd (3)] ∈ R^69 (Methods, "Locomotion Policy"). The ``no_beta``
ablation, the paper's "standard multi-gait locomotion policy with no pseudo procedural memory",
keeps of β_L only the contact schedule c_ref, the gait clock a multi-gait policy needs to know
which gait to step, and drops the foot position references (57 values; docs/design.md says why).
"""

from __future__ import annotations

import numpy as np

from lta_estimator.estimator import STATE_DIM, STATE_LAYOUT
from lta_core import constants as C

BETA_L_LAYOUT = (("c_ref", 4), ("p_x", 4), ("p_y", 4), ("p_z", 4))   # lta_bgs.scheduler.beta_l
COMMAND_LAYOUT = (("v_cmd", 3),)
BETA_L_DIM = sum(size for _, size in BETA_L_LAYOUT)
NO_BETA_LAYOUT = BETA_L_LAYOUT[:1]                                    # c_ref alone
NO_BETA_DIM = sum(size for _, size in NO_BETA_LAYOUT)
COMMAND_DIM = sum(size for _, size in COMMAND_LAYOUT)
# The paper's π_L and its two ablations: without β_L, and with simulator truth for s.
VARIANTS = ("bio", "no_beta", "no_se")


def observation_dim(variant: str) -> int:
    return (NO_BETA_DIM if variant == "no_beta" else BETA_L_DIM) + STATE_DIM + COMMAND_DIM


def locomotion_observation(beta_l: np.ndarray, state: np.ndarray, v_cmd: np.ndarray, variant: str) -> np.ndarray:
    """(N, 16), (N, 50), (N, 3) -> (N, 69) (or (N, 57) for ``no_beta``: c_ref, s, v_cmd)."""
    beta = beta_l[:, :NO_BETA_DIM] if variant == "no_beta" else beta_l
    return np.concatenate([beta, state, v_cmd], axis=1)


def observation_terms(variant: str) -> list[tuple[str, slice]]:
    """(name, columns) of each term of o_L, in order: "beta_L.p_z", "s.v_body", "v_cmd", ..."""
    beta = NO_BETA_LAYOUT if variant == "no_beta" else BETA_L_LAYOUT
    return layout_terms([("beta_L", beta), ("s", STATE_LAYOUT), ("", COMMAND_LAYOUT)])


def layout_terms(groups: list[tuple[str, tuple[tuple[str, int], ...]]]) -> list[tuple[str, slice]]:
    """(name, columns) of the terms of (prefix, layout) groups laid one after another."""
    terms, start = [], 0
    for prefix, layout in groups:
        for name, size in layout:
            terms.append((f"{prefix}.{name}" if prefix else name, slice(start, start + size)))
            start += size
    return terms


def non_finite_terms(observation: np.ndarray, variant: str) -> list[str]:
    """The terms of o_L (N, dim) holding NaN or inf, each with the first robots it is in."""
    return non_finite_layout_terms(observation, observation_terms(variant))


def non_finite_layout_terms(observation: np.ndarray, terms: list[tuple[str, slice]]) -> list[str]:
    """The ``terms`` ((name, columns), as ``layout_terms`` gives them) of an observation (N, dim)
    holding NaN or inf, each with the first robots it is in."""
    bad = ~np.isfinite(observation)
    if not bad.any():
        return []
    found = []
    for name, columns in terms:
        robots = np.flatnonzero(bad[:, columns].any(axis=1))
        if len(robots):
            found.append(f"{name} (robots {', '.join(map(str, robots[:5]))}{', ...' if len(robots) > 5 else ''})")
    return found


def joint_targets(action: np.ndarray) -> np.ndarray:
    """q* = 0.8 a + q_nominal (authors' code), clipped to the joint limits."""
    return np.clip(C.ACTION_SCALE * action + C.NOMINAL_Q, C.JOINT_LOWER, C.JOINT_UPPER)
