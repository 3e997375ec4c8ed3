"""A π_L deployment file, loaded and checked: the locomotion node and ``lta_bringup.run``'s
checks before start-up load it the same way, so a bad file fails with one line in both; and the
variant it was trained as (``policy_variant``), which ``run`` gives the nodes."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import torch

from lta_bgs.scheduler import DEFAULT_STANCE_FEET
from lta_policies.observation import VARIANTS, observation_dim
from lta_policies.ppo_config import EXPORT_FORMAT, load_actor
from lta_policies.recipes import read_record
from lta_core import constants

DEFAULT_VARIANT = "bio"  # the paper's π_L; the node's ``variant`` parameter chooses another


def not_a_deployment_file(path: Path, error: Exception) -> ValueError:
    first_line = (str(error).strip().splitlines() or [""])[0]
    return ValueError(f"{path} is not a π_L deployment file ({type(error).__name__}: {first_line})")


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
        raise not_a_deployment_file(path, error) from error
    if actor.obs_dim != observation_dim(variant):
        raise ValueError(f"{path} takes {actor.obs_dim} inputs; variant '{variant}' gives {observation_dim(variant)}")
    if actor.num_actions != constants.NUM_JOINTS:
        raise ValueError(f"{path} gives {actor.num_actions} actions, the A1 has {constants.NUM_JOINTS} joints")
    return actor


@dataclass(frozen=True)
class PolicyVariant:
    """The variant of a π_L file and where it was found."""

    variant: str
    source: str             # "recorded in the file", "recorded in pi_L_bio.json", ...
    assumed: bool = False   # nothing records it: the default for the file's input size


def policy_variant(path: Path) -> PolicyVariant:
    """The variant π_L ``path`` was trained as, from the first of: the file itself (``export_actor``'s
    ``variant``); its ship record ``<name>.json`` (its ``variant``, or, in records written before
    ship wrote one, the variant its evaluation ran); the run's ``config.json`` beside a run's
    actor.pt (``env.variant``). With no record, the input size: 57 is no_beta's
    alone; 69, bio's and no_se's, is taken as bio (``assumed``). ValueError in one line for a file or
    record that cannot be read, an unknown variant, or one that does not take the file's inputs."""
    if not path.is_file():
        raise ValueError(f"no policy file {path}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        if blob.get("format") != EXPORT_FORMAT:
            raise ValueError(f"not an {EXPORT_FORMAT} file")
        inputs = int(blob["layer_dims"][0])
    except Exception as error:  # noqa: BLE001 - as in load_policy: any of them means a damaged file
        raise not_a_deployment_file(path, error) from error
    found = (blob["variant"], "recorded in the file", path) if "variant" in blob else recorded_variant(path)
    if found is not None:
        variant, source, record = found
        if variant not in VARIANTS:
            raise ValueError(f"{record}: recorded variant {variant!r} is not a π_L variant; valid: {', '.join(VARIANTS)}")
        if observation_dim(variant) != inputs:
            raise ValueError(f"{record} records variant '{variant}' ({observation_dim(variant)} inputs), "
                             f"but {path} takes {inputs}")
        return PolicyVariant(variant, source)
    return variant_of_inputs(path, inputs)


def variant_of_inputs(path: Path, inputs: int) -> PolicyVariant:
    """The variant a π_L with ``inputs`` inputs and no record is taken as: the one variant that takes
    them, else bio (``assumed``); ValueError when none does."""
    fits = [v for v in VARIANTS if observation_dim(v) == inputs]
    if len(fits) == 1:
        return PolicyVariant(fits[0], f"no record; {inputs} inputs are {fits[0]}'s alone")
    if DEFAULT_VARIANT in fits:
        others = ", ".join(v for v in fits if v != DEFAULT_VARIANT)
        return PolicyVariant(DEFAULT_VARIANT, f"assumed: no record says, and {others} takes {inputs} inputs too",
                             assumed=True)
    raise ValueError(f"{path} takes {inputs} inputs; no π_L variant does "
                     f"({', '.join(f'{v} {observation_dim(v)}' for v in VARIANTS)})")


def recorded_variant(path: Path) -> tuple[object, str, Path] | None:
    """(variant, where it was read, the record) from the records beside π_L ``path``: its ship
    record, else its run's config.json; None when neither names one."""
    record, config = path.with_suffix(".json"), path.parent / "config.json"
    if record.is_file():
        data = read_record(record)
        evaluation = data.get("evaluation")
        variant = data.get("variant", evaluation.get("variant") if isinstance(evaluation, dict) else None)
        if variant is not None:
            return variant, f"recorded in {record.name}", record
    if config.is_file():
        env = read_record(config).get("env")
        if isinstance(env, dict) and env.get("variant") is not None:
            return env["variant"], f"recorded in its run's {config.name}", config
    return None


def checkpoint_stance_feet(checkpoint: Path) -> str:
    """The scheduler's ``stance_feet`` a training checkpoint's run trained with: its config.json's, or
    "base" (every run's before the option existed) when it records none; ValueError in one line
    for a record that cannot be read."""
    config = checkpoint.parent / "config.json"
    env = read_record(config).get("env") if config.is_file() else None
    return env.get("stance_feet", DEFAULT_STANCE_FEET) if isinstance(env, dict) else DEFAULT_STANCE_FEET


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
    try:
        trained_with = read_record(gait_policy.with_suffix(".json")).get("locomotion_policy", {})
    except ValueError:
        return None   # no record, or a damaged one (load_gait_policy_file reports that)
    sha = trained_with.get("sha256") if isinstance(trained_with, dict) else None
    if not sha:
        return None
    running = file_sha256(locomotion_policy)
    if sha == running:
        return None
    return (f"π_G {gait_policy.name} was trained with another π_L ({trained_with.get('file', '?')}, sha256 "
            f"{sha[:12]}) than {locomotion_policy.name} (sha256 {running[:12]}): "
            "its gait choices may not suit this π_L")


def gait_record_path(path: Path) -> Path:
    """Where the record of the π_G file ``path`` is: ``ship``'s .json beside it, else (a run's
    actor.pt) the run's config.json."""
    sidecar = path.with_suffix(".json")
    return sidecar if sidecar.is_file() else path.parent / "config.json"


def gait_policy_record(path: Path) -> dict:
    """What the training of the π_G file ``path`` recorded: ``ship``'s .json beside it, or for a
    run's own actor.pt the run's config.json (variant and settings); {} when there is neither.
    ValueError in one line for a record that cannot be read."""
    source = gait_record_path(path)
    if not source.is_file():
        return {}
    try:
        record = json.loads(source.read_text())
        if source.name == "config.json":
            if record.get("policy") != "gait":
                return {}
            record = {"variant": record["settings"]["variant"], "settings": record["settings"]}
        if not isinstance(record.get("settings", {}), dict):
            raise TypeError("settings is not a mapping")
    except (OSError, ValueError, AttributeError, KeyError, TypeError) as error:
        raise ValueError(f"{source} is not a π_G record ({type(error).__name__}: {error})") from error
    return record


def load_gait_policy_file(path: Path) -> tuple[object, int]:
    """The deployed π_G of ``path`` and the control ticks per π_G step it was trained at (its
    record's settings.policy_ratio, ``gait_policy_record``; 1 without one); ValueError in one line
    when it cannot serve. The gait selector node, ``lta_bringup.run``'s check before start-up and
    ``evaluate gait`` use it."""
    from lta_policies.gait_observation import load_gait_policy

    if not path.is_file() and path == DEFAULT_GAIT_POLICY:
        raise ValueError(f"no trained π_G at {path} (the default of the 'learned' selector): {TRAIN_GAIT_HINT}, "
                         "or pass another file")
    actor = load_gait_policy(path)
    record = gait_policy_record(path)
    ratio = record.get("settings", {}).get("policy_ratio", 1)
    if isinstance(ratio, bool) or not isinstance(ratio, int) or ratio < 1:
        raise ValueError(f"{gait_record_path(path)}: settings.policy_ratio must be an integer >= 1, got {ratio!r}")
    return actor, ratio
