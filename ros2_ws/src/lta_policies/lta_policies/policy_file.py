"""A π_L deployment file, loaded and checked: the locomotion node and ``lta_bringup.run``'s
checks before start-up load it the same way, so a bad file fails with one line in both."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from lta_policies.observation import VARIANTS, observation_dim
from lta_policies.ppo_config import load_actor
from lta_core import constants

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


# --- π_G ------------------------------------------------------------------------------------------
DEFAULT_GAIT_POLICY = Path(__file__).parent / "data" / "pi_G_uni.pt"   # what `ship` writes for --variant uni
TRAIN_GAIT_HINT = ("train one with `python -m lta_policies.train gait --variant uni` and ship it with "
                   "`python -m lta_policies.ship RUN_DIR`")


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def partner_mismatch(gait_policy: Path, locomotion_policy: Path) -> str | None:
    """Why π_G ``gait_policy`` may not suit π_L ``locomotion_policy``: its record (``ship``'s
    .json) names the π_L it was trained with, by sha256, and that is another file. None when
    they match or the π_G has no record to tell."""
    sidecar = gait_policy.with_suffix(".json")
    try:
        trained_with = json.loads(sidecar.read_text()).get("locomotion_policy", {})
    except (OSError, ValueError, AttributeError):
        return None   # load_gait_policy_file reports a damaged record
    sha = trained_with.get("sha256") if isinstance(trained_with, dict) else None
    if not sha or sha == file_sha256(locomotion_policy):
        return None
    return (f"π_G {gait_policy.name} was trained with another π_L ({trained_with.get('file', '?')}, sha256 "
            f"{sha[:12]}) than {locomotion_policy.name} (sha256 {file_sha256(locomotion_policy)[:12]}): "
            "its gait choices may not suit this π_L")


def load_gait_policy_file(path: Path) -> tuple[object, int]:
    """The deployed π_G of ``path`` and the control ticks per π_G step it was trained at (its
    ``ship`` .json's settings.policy_ratio; 1 without a .json); ValueError in one line when it
    cannot serve. The gait selector node and ``lta_bringup.run``'s check before start-up both use it."""
    from lta_policies.gait_observation import load_gait_policy

    if not path.is_file() and path == DEFAULT_GAIT_POLICY:
        raise ValueError(f"no trained π_G at {path} (the default of the 'learned' selector): {TRAIN_GAIT_HINT}, "
                         "or pass another file")
    actor = load_gait_policy(path)
    sidecar = path.with_suffix(".json")
    if not sidecar.is_file():
        return actor, 1
    try:
        ratio = json.loads(sidecar.read_text()).get("settings", {}).get("policy_ratio", 1)
    except (OSError, ValueError, AttributeError) as error:
        raise ValueError(f"{sidecar} is not a π_G record ({type(error).__name__}: {error})") from error
    if isinstance(ratio, bool) or not isinstance(ratio, int) or ratio < 1:
        raise ValueError(f"{sidecar}: settings.policy_ratio must be an integer >= 1, got {ratio!r}")
    return actor, ratio
