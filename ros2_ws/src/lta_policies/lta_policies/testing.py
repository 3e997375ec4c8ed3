"""Hand-made deployed policies for tests: a π_G whose choices a test can work out by hand; and a
way to test the stack as if no π_G were shipped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NUM_GAITS
from lta_policies.gait_observation import GAIT_OBS_DIM
from lta_policies.ppo_config import EXPORT_FORMAT


def write_linear_gait_policy(path: Path, weight: np.ndarray, bias: np.ndarray, inputs: int = GAIT_OBS_DIM) -> Path:
    """A deployed π_G of one linear layer, logits = W o_G + b (W (8, inputs), b (8,)), in the
    lta_actor/1 format, with an identity observation normaliser."""
    torch.save({"format": EXPORT_FORMAT, "layer_dims": [inputs, NUM_GAITS], "activation": "LeakyReLU",
                "activation_param": 0.01, "obs_eps": 0.0, "obs_groups": ["policy"], "train_std": None,
                "state_dict": {"obs_mean": torch.zeros(inputs), "obs_std": torch.ones(inputs),
                               "mlp.0.weight": torch.as_tensor(weight, dtype=torch.float32),
                               "mlp.0.bias": torch.as_tensor(bias, dtype=torch.float32)}}, path)
    return path


def hide_shipped_gait_policy(monkeypatch, tmp_path: Path) -> Path:
    """Make the default π_G file (policy_file.DEFAULT_GAIT_POLICY, as the selector node and
    ``lta_bringup.run`` read it) a path with no file, whatever lta_policies/data holds."""
    from lta_policies import gait_selector_node, policy_file

    missing = tmp_path / "data" / policy_file.DEFAULT_GAIT_POLICY.name
    for module in (policy_file, gait_selector_node):
        monkeypatch.setattr(module, "DEFAULT_GAIT_POLICY", missing)
    return missing
