"""Training recipes and the command range a policy's record gives the stack."""

import dataclasses
import json

import pytest
import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.commands import WIDE_COMMANDS, CommandConfig
from lta_policies.recipes import RECIPES, command_limits, trained_recipe


def test_command_limits_are_the_largest_commands_a_recipe_draws():
    assert CommandConfig().limits() == (1.5, 0.0, 1.0, 0.0)     # Table 4: no v_y, forward only
    assert command_limits("flat") == command_limits("rough") == (1.5, 0.0, 1.0, 0.0)
    assert command_limits("robust") == (2.5, 0.5, 1.0, 0.0)     # run's v_x, trot's v_y
    assert WIDE_COMMANDS.limits() == command_limits("robust")
    # Per-gait v_y ranges that are never drawn (no lateral share) are no v_y at all.
    assert dataclasses.replace(WIDE_COMMANDS, lateral_share=0.0).limits() == (2.5, 0.0, 1.0, 0.0)
    assert CommandConfig(vx_range=(-0.5, 1.0), yaw_rate_range=(-0.3, 0.7)).limits() == (1.0, 0.0, 0.7, 0.5)
    # Backward commands reach a fraction of the forward range, with the reach.
    assert CommandConfig(backward_fraction=0.2).limits().vx_backward == pytest.approx(0.3)
    assert command_limits("robust", 0.8, backward_fraction=0.25) == pytest.approx((2.0, 0.4, 1.0, 0.5))
    assert set(RECIPES) == {"flat", "rough", "robust"}
    # Part-way through the command curriculum, the per-gait ranges shrink; ω_z is absolute.
    assert command_limits("robust", 0.8) == pytest.approx((2.0, 0.4, 1.0, 0.0))
    assert command_limits("flat", 0.8) == (1.5, 0.0, 1.0, 0.0)     # Table 4 has no curriculum
    with pytest.raises(ValueError, match="reach"):
        command_limits("robust", 0.0)


@pytest.mark.skipif(not SHIPPED_LOCOMOTION_POLICY.is_file(), reason="no shipped π_L")
def test_the_shipped_policy_records_its_recipe():
    recipe, record, reach, backward = trained_recipe(SHIPPED_LOCOMOTION_POLICY)
    stages = json.loads(record.read_text())["stages"]
    assert record == SHIPPED_LOCOMOTION_POLICY.with_suffix(".json")
    assert recipe == stages[-1].get("recipe", "flat")
    assert reach == stages[-1].get("command_reach", 1.0)
    assert backward == stages[-1].get("backward_fraction")


def test_a_run_gives_its_last_sessions_recipe_and_bad_records_fail_in_one_line(tmp_path):
    checkpoint = tmp_path / "model_10.pt"
    assert trained_recipe(checkpoint) is None                    # no record beside it
    record = tmp_path / "provenance.json"
    record.write_text(json.dumps({"sessions": [{"recipe": "flat"}, {"recipe": "robust"}]}))
    assert trained_recipe(checkpoint) == ("robust", record, 1.0, None)
    assert trained_recipe(tmp_path / "actor.pt") == ("robust", record, 1.0, None)
    record.write_text(json.dumps({"sessions": [{"recipe": "robust", "command_reach": 0.7}]}))
    assert trained_recipe(tmp_path / "actor.pt") == ("robust", record, 0.7, None)   # the session's end
    # A checkpoint's own curricula say how far it had got.
    torch.save({"iter": 10, "infos": {"curricula": {"commands": {"reach": 0.85, "ended": []}}}}, checkpoint)
    assert trained_recipe(checkpoint) == ("robust", record, 0.85, None)
    checkpoint.unlink()
    record.write_text(json.dumps({"sessions": [{"recipe": "robust", "backward_fraction": 0.25}]}))
    assert trained_recipe(checkpoint).limits() == (2.5, 0.5, 1.0, 0.625)   # backward: a quarter of run's 2.5
    record.write_text(json.dumps({"sessions": [{"command": "train"}]}))   # before recipes existed
    assert trained_recipe(checkpoint) == ("flat", record, 1.0, None)
    # The deployment file's own record comes first.
    (tmp_path / "model_10.json").write_text(json.dumps({"stages": [{"recipe": "robust"},
                                                                   {"recipe": "rough", "command_reach": 0.9}]}))
    assert trained_recipe(checkpoint) == ("rough", tmp_path / "model_10.json", 0.9, None)
    (tmp_path / "model_10.json").unlink()
    for text, needle in (("{not json", "is not a training record"), ('{"runs": []}', "is not a training record"),
                         ('{"sessions": [{"recipe": "lava"}]}', "unknown recipe 'lava'"),
                         ('{"sessions": [{"command_reach": 1.5}]}', "command_reach must lie in"),
                         ('{"sessions": [{"command_reach": "far"}]}', "is not a training record"),
                         ('{"sessions": [{"backward_fraction": 2}]}', "backward_fraction must lie in"),
                         ('{"sessions": [{"backward_fraction": "far"}]}', "is not a training record")):
        record.write_text(text)
        with pytest.raises(ValueError, match=needle):
            trained_recipe(checkpoint)
