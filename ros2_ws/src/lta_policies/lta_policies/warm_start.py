"""Start PPO from deployment weights (an ``export_actor`` file): the actor's MLP, observation
normaliser and training std are loaded into a runner, the critic starts fresh and learns first.

Shipped policies keep only their deployment weights in git, not their full checkpoints, so this
is how training carries on from a shipped π_L. It imports nothing of lta_policies: the benchmark's
worker loads this file by path to warm-start a baseline commit's runner the same way.
"""

from __future__ import annotations

from pathlib import Path

import torch

DEPLOYMENT_FORMAT = "lta_actor/1"   # ppo_config.EXPORT_FORMAT, the format this reads
# A normaliser count this large moves by a millionth per sample: the shipped statistics hold,
# as they would have after the shipped policy's 51 M training samples.
TRUSTED_NORMALISER_COUNT = 10**7


def is_deployment_file(path: Path) -> bool:
    """Whether ``path`` holds deployment weights (else, e.g., an rsl_rl checkpoint)."""
    blob = torch.load(path, map_location="cpu", weights_only=True)
    return isinstance(blob, dict) and blob.get("format") == DEPLOYMENT_FORMAT


def load_deployed_actor(runner, path: Path) -> None:
    """Put the deployment weights at ``path`` into the runner's actor (shapes must match); their
    training std, clamped to the runner's std range."""
    blob = torch.load(path, map_location="cpu", weights_only=True)
    if blob.get("format") != DEPLOYMENT_FORMAT:
        raise ValueError(f"{path}: not a deployment weights file ({DEPLOYMENT_FORMAT})")
    actor = runner.alg.get_policy()
    state = blob["state_dict"]
    device = next(actor.parameters()).device
    try:
        actor.mlp.load_state_dict({k[len("mlp."):]: v.to(device) for k, v in state.items() if k.startswith("mlp.")})
    except RuntimeError as error:
        raise ValueError(f"{path}: its actor does not fit this run's ({error})") from None
    norm = actor.obs_normalizer
    norm._mean.copy_(state["obs_mean"].reshape(norm._mean.shape))
    norm._std.copy_(state["obs_std"].reshape(norm._std.shape))
    norm._var.copy_(norm._std.square())
    norm.count.fill_(TRUSTED_NORMALISER_COUNT)
    if blob.get("train_std") is not None:
        # Within this run's std range: a policy trained under a lower floor (--min-std) starts at
        # this run's, not a tick later when the floor's step hook would move a held actor.
        with torch.no_grad():
            actor.distribution.std_param.copy_(blob["train_std"].clamp(*actor.distribution.std_range))


def freeze_actor(runner, iterations: int):
    """For the next ``iterations`` PPO updates, optimiser steps leave the actor as it is (its
    gradients are dropped before each step), so that a fresh critic learns the values of a good
    policy before its advantages move it. Returns the hook's handle."""
    params = list(runner.alg.get_policy().parameters())
    steps_left = [iterations * runner.alg.num_learning_epochs * runner.alg.num_mini_batches]

    def drop_actor_gradients(*_args, **_kwargs) -> None:
        if steps_left[0] > 0:
            steps_left[0] -= 1
            for p in params:
                p.grad = None

    return runner.alg.optimizer.register_step_pre_hook(drop_actor_gradients)
