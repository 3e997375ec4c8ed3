"""A π_L deployment file, loaded and checked: the locomotion node and ``lta_bringup.run``'s
checks before start-up load it the same way, so a bad file fails with one line in both."""

from __future__ import annotations

from pathlib import Path

from lta_policies.observation import VARIANTS, observation_dim
from lta_policies.ppo_config import load_actor
from lta_sim import constants

DEFAULT_VARIANT = "bio"  # the paper's π_L; the node's ``variant`` parameter chooses another


def load_policy(path: Path, variant: str):
    """The actor of ``path`` for ``variant``; ValueError in one line when it cannot serve."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant '{variant}'; valid: {', '.join(VARIANTS)}")
    if not path.is_file():
        raise ValueError(f"no policy file {path}")
    try:
        actor = load_actor(path)
    # A damaged file fails anywhere in torch.load or load_state_dict, with any of a dozen
    # exception types (zip, pickle, missing keys, shapes): all mean "not a deployment file".
    except Exception as error:  # noqa: BLE001
        first_line = (str(error).strip().splitlines() or [""])[0]
        raise ValueError(f"{path} is not a π_L deployment file ({type(error).__name__}: {first_line})") from error
    if actor.obs_dim != observation_dim(variant):
        raise ValueError(f"{path} takes {actor.obs_dim} inputs; variant '{variant}' gives {observation_dim(variant)}")
    if actor.num_actions != constants.NUM_JOINTS:
        raise ValueError(f"{path} gives {actor.num_actions} actions, the A1 has {constants.NUM_JOINTS} joints")
    return actor
