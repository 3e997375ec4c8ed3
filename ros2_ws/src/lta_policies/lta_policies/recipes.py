"""π_L's training recipes (``train locomotion --recipe``) and what a policy's record says of them.

A recipe is the terrain and the commands of the training env. The command range it trains over is
also the range the stack accepts on /cmd_vel for that policy (issue 16: the limits come from the
policy's own record, not from a constant that can disagree with it).
"""

from __future__ import annotations

import dataclasses
import json
import pickle
from pathlib import Path
from typing import NamedTuple

from lta_policies.commands import WIDE_COMMANDS, CommandConfig, CommandLimits

# Recipe -> (terrain, commands). "flat" is the paper's: flat ground, Supplementary Table 4's
# commands; "rough" keeps those commands on a terrain curriculum; "robust" adds WIDE_COMMANDS.
RECIPES: dict[str, tuple[str, CommandConfig]] = {
    "flat": ("flat", CommandConfig()),
    "rough": ("curriculum", CommandConfig()),
    "robust": ("curriculum", WIDE_COMMANDS),
}
DEFAULT_RECIPE = "flat"   # also the recipe of every stage recorded before recipes existed


def read_record(path: Path) -> dict:
    """A training record (a ship record, a run's provenance.json or config.json) as its JSON
    object; ValueError in one line when it cannot be read or is not an object."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise ValueError(f"{path} is not a training record ({type(error).__name__}: {error})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a training record (a JSON {type(data).__name__}, not an object)")
    return data


class TrainedRecipe(NamedTuple):
    """What a policy's record says of its training commands: the recipe, the record that says so,
    how far the command curriculum had widened the recipe's ranges (1: all of them) and the
    backward commands it was given over the recipe's (``train --backward-fraction``; None: the recipe's)."""
    recipe: str
    record: Path
    reach: float = 1.0
    backward_fraction: float | None = None

    def limits(self) -> CommandLimits:
        return command_limits(self.recipe, self.reach, self.backward_fraction)


def saved_reach(checkpoint: dict) -> float | None:
    """The command reach a loaded training checkpoint saved with its curricula (``infos``);
    None when it has none (no command curriculum)."""
    try:
        return float((checkpoint.get("infos") or {})["curricula"]["commands"]["reach"])
    except (KeyError, TypeError, ValueError, AttributeError):
        return None


def checkpoint_reach(checkpoint: Path) -> float | None:
    """``saved_reach`` of a checkpoint file (model_<it>.pt); None also when it cannot be read."""
    import torch

    try:
        blob = torch.load(checkpoint, map_location="cpu", weights_only=True)
    except (OSError, EOFError, pickle.UnpicklingError, RuntimeError):  # the π_L loader's to report
        return None
    return saved_reach(blob) if isinstance(blob, dict) else None


def trained_recipe(policy: Path) -> TrainedRecipe | None:
    """The recipe ``policy`` was last trained with, the record that says so, the command reach and
    the backward fraction:
    the shipped record beside deployment weights (``<name>.json``, its last stage) or the run's
    ``provenance.json`` beside a checkpoint or a run's actor.pt (its last session; a checkpoint's
    own saved reach first). None when neither record is there; ValueError in one line for a
    record that cannot be read."""
    for record, key in ((policy.with_suffix(".json"), "stages"), (policy.parent / "provenance.json", "sessions")):
        if not record.is_file():
            continue
        data = read_record(record)
        try:
            entries = data[key]
            last = entries[-1] if entries else {}
            recipe = last.get("recipe", DEFAULT_RECIPE)
            reach = float(last.get("command_reach", 1.0))
            backward = last.get("backward_fraction")
            backward = None if backward is None else float(backward)
        except (KeyError, TypeError, AttributeError, ValueError) as error:
            raise ValueError(f"{record} is not a training record ({type(error).__name__}: {error})") from None
        if recipe not in RECIPES:
            raise ValueError(f"{record}: unknown recipe {recipe!r}; known: {', '.join(RECIPES)}")
        if key == "sessions" and policy.name.startswith("model_") and policy.is_file():
            reach = checkpoint_reach(policy) or reach
        if not 0.0 < reach <= 1.0:
            raise ValueError(f"{record}: command_reach must lie in (0, 1], got {reach}")
        if backward is not None and not 0.0 <= backward <= 1.0:
            raise ValueError(f"{record}: backward_fraction must lie in [0, 1], got {backward}")
        return TrainedRecipe(recipe, record, reach, backward)
    return None


def command_limits(recipe: str, reach: float = 1.0, backward_fraction: float | None = None) -> CommandLimits:
    """The limits of the commands ``recipe`` trains over at ``reach``, with ``backward_fraction``
    in place of the recipe's when given."""
    commands = RECIPES[recipe][1]
    if backward_fraction is not None:
        commands = dataclasses.replace(commands, backward_fraction=backward_fraction)
    return commands.limits(reach)
