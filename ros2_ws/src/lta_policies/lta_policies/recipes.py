"""π_L's training recipes (``train locomotion --recipe``) and what a policy's record says of them.

A recipe is the terrain and the commands of the training env. The command range it trains over is
also the range the stack accepts on /cmd_vel for that policy (issue 16: the limits come from the
policy's own record, not from a constant that can disagree with it).
"""

from __future__ import annotations

import json
from pathlib import Path

from lta_policies.commands import WIDE_COMMANDS, CommandConfig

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


def trained_recipe(policy: Path) -> tuple[str, Path] | None:
    """The recipe ``policy`` was last trained with, and the record that says so: the shipped
    record beside deployment weights (``<name>.json``, its last stage) or the run's
    ``provenance.json`` beside a checkpoint or a run's actor.pt (its last session). None when
    neither is there; ValueError in one line for a record that cannot be read."""
    for record, key in ((policy.with_suffix(".json"), "stages"), (policy.parent / "provenance.json", "sessions")):
        if not record.is_file():
            continue
        data = read_record(record)
        try:
            entries = data[key]
            recipe = entries[-1].get("recipe", DEFAULT_RECIPE) if entries else DEFAULT_RECIPE
        except (KeyError, TypeError, AttributeError) as error:
            raise ValueError(f"{record} is not a training record ({type(error).__name__}: {error})") from None
        if recipe not in RECIPES:
            raise ValueError(f"{record}: unknown recipe {recipe!r}; known: {', '.join(RECIPES)}")
        return recipe, record
    return None


def command_limits(recipe: str) -> tuple[float, float, float]:
    """(|v_x|, |v_y|, |omega_z|) limits of the commands ``recipe`` trains over."""
    return RECIPES[recipe][1].limits()
