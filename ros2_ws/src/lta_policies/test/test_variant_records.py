"""A π_L's variant travels with it: ``train``'s actor.pt and ``ship``'s file and record say it."""

from __future__ import annotations

import json

import torch

from lta_policies import ship
from lta_policies.policy_file import PolicyVariant, policy_variant
from lta_policies.train import main as train_main


def test_train_and_ship_record_the_variant(tmp_path, monkeypatch):
    runs, out = tmp_path / "runs", tmp_path / "data"
    assert train_main(["locomotion", "--variant", "no_se", "--envs", "4", "--steps", "4", "--threads", "1",
                       "--iterations", "1", "--runs-dir", str(runs)]) == 0
    (run,) = runs.iterdir()
    # Read from actor.pt itself: the run's config.json beside it would say no_se too.
    assert policy_variant(run / "actor.pt") == PolicyVariant("no_se", "recorded in the file")
    monkeypatch.setattr(ship, "evaluate", lambda *args, **kwargs: {"variant": args[1]})   # not what is tested here
    monkeypatch.setattr(ship, "format_result", str)
    assert ship.main([str(run), "--name", "pi_L_test", "--out-dir", str(out)]) == 0
    assert torch.load(out / "pi_L_test.pt", weights_only=True)["variant"] == "no_se"
    assert json.loads((out / "pi_L_test.json").read_text())["variant"] == "no_se"
