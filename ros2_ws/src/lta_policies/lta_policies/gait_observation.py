"""o_G, the gait-selection policy's observation and action: one definition for the training env
and the node.

o_G = [s (50), β_G (10), v_cmd (3), v̇_cmd (3), Γ*_{t−1} (8, one-hot)] ∈ R^74 (Methods, "Gait
Selection Policy"; the paper says R^66, see docs/design.md "π_G"). β_G = [c_ref, p_z_ref,
Ω_stab, κ] is ``lta_bgs.scheduler.GaitOutput.beta_G``.

π_G's action is a categorical choice among the eight gaits: the deployed network outputs eight
logits and the gait is their argmax (``gait_from_logits``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NUM_GAITS
from lta_estimator.estimator import STATE_LAYOUT
from lta_policies.observation import layout_terms

BETA_G_LAYOUT = (("c_ref", 4), ("p_z", 4), ("omega_stab", 1), ("kappa", 1))   # GaitOutput.beta_G
GAIT_COMMAND_LAYOUT = (("v_cmd", 3), ("v_dot_cmd", 3), ("last_gait", NUM_GAITS))
GAIT_OBS_GROUPS = [("s", STATE_LAYOUT), ("beta_G", BETA_G_LAYOUT), ("", GAIT_COMMAND_LAYOUT)]
GAIT_OBS_DIM = sum(size for _, layout in GAIT_OBS_GROUPS for _, size in layout)


def one_hot_gaits(gait: np.ndarray) -> np.ndarray:
    """(N,) gait ids -> (N, 8) one-hot rows."""
    return np.eye(NUM_GAITS)[np.asarray(gait, dtype=int)]


def gait_observation(state: np.ndarray, beta_g: np.ndarray, v_cmd: np.ndarray, v_dot_cmd: np.ndarray,
                     last_gait: np.ndarray) -> np.ndarray:
    """(N, 50), (N, 10), (N, 3), (N, 3), (N,) gait ids -> (N, 74)."""
    return np.concatenate([state, beta_g, v_cmd, v_dot_cmd, one_hot_gaits(last_gait)], axis=1)


def gait_observation_terms() -> list[tuple[str, slice]]:
    """(name, columns) of each term of o_G, in order: "s.gravity_body", ..., "beta_G.kappa", "last_gait"."""
    return layout_terms(GAIT_OBS_GROUPS)


def non_finite_gait_terms(observation: np.ndarray) -> list[str]:
    """The terms of o_G (N, 74) holding NaN or inf, each with the first robots it is in."""
    bad = ~np.isfinite(observation)
    if not bad.any():
        return []
    found = []
    for name, columns in gait_observation_terms():
        robots = np.flatnonzero(bad[:, columns].any(axis=1))
        if len(robots):
            found.append(f"{name} (robots {', '.join(map(str, robots[:5]))}{', ...' if len(robots) > 5 else ''})")
    return found


def gait_from_logits(logits: torch.Tensor | np.ndarray) -> np.ndarray:
    """(N, 8) logits -> (N,) gait ids: the deterministic choice of a deployed π_G."""
    return np.asarray(torch.as_tensor(logits).argmax(dim=-1), dtype=int)


def load_gait_policy(path: Path):
    """The deployed π_G of ``path`` (obs (N, 74) -> logits (N, 8)); ValueError in one line when it
    cannot serve."""
    from lta_policies.ppo_config import load_actor

    if not path.is_file():
        raise ValueError(f"no π_G file {path}")
    try:
        actor = load_actor(path)
    except Exception as error:  # noqa: BLE001  (as policy_file.load_policy: any damage means "not a π_G file")
        first_line = (str(error).strip().splitlines() or [""])[0]
        raise ValueError(f"{path} is not a π_G deployment file ({type(error).__name__}: {first_line})") from error
    if actor.obs_dim != GAIT_OBS_DIM:
        raise ValueError(f"{path} takes {actor.obs_dim} inputs; o_G has {GAIT_OBS_DIM}")
    if actor.num_actions != NUM_GAITS:
        raise ValueError(f"{path} gives {actor.num_actions} outputs; π_G chooses among {NUM_GAITS} gaits")
    return actor
