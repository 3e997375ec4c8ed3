"""A categorical action distribution for rsl_rl (rsl-rl-lib 5.5.1), so that PPO trains π_G's
choice among the eight gaits as the discrete choice it is.

rsl-rl-lib 5.5.1 ships Gaussian, heteroscedastic Gaussian and Beta distributions
(``rsl_rl.modules.distribution``), none discrete. Its ``MLPModel`` builds any ``Distribution``
subclass named by ``distribution_cfg["class_name"]`` ("module:Class"), sizes the MLP's last layer
by the distribution's ``input_dim`` and stores actions of ``env.num_actions`` entries. So this
subclass takes eight logits (``input_dim``) and gives an action of one entry, the gait id as a
float (``output_dim`` = ``num_actions`` = 1); ``log_prob`` and ``entropy`` return (N,) as PPO
expects. Deployment needs none of it: the exported MLP outputs the logits, and the gait is their
argmax (``lta_policies.gait_observation.gait_from_logits``).
"""

from __future__ import annotations

import torch
from rsl_rl.modules.distribution import Distribution
from torch import nn
from torch.distributions import Categorical

from lta_bgs.gaits import NUM_GAITS

CLASS_NAME = "lta_policies.gait_distribution:CategoricalDistribution"
# The last layer's weights start this small (and its bias at 0), so the first policy is close to
# uniform over the gaits (the usual initialisation of a discrete PPO head, e.g. CleanRL's 0.01).
HEAD_INIT_SCALE = 0.01


class CategoricalDistribution(Distribution):
    """Categorical over ``num_categories`` classes; the action is the class index, shape (..., 1)."""

    def __init__(self, output_dim: int, num_categories: int = NUM_GAITS) -> None:
        if output_dim != 1:
            raise ValueError(f"a categorical action has one entry (the class index), got num_actions = {output_dim}")
        if num_categories < 2:
            raise ValueError(f"need at least 2 categories, got {num_categories}")
        super().__init__(output_dim)
        self.num_categories = int(num_categories)
        self._distribution: Categorical | None = None

    def update(self, mlp_output: torch.Tensor) -> None:
        self._distribution = Categorical(logits=mlp_output.float(), validate_args=False)

    def sample(self) -> torch.Tensor:
        return self._distribution.sample().unsqueeze(-1).float()  # type: ignore[union-attr]

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return mlp_output.argmax(dim=-1, keepdim=True).float()

    def as_deterministic_output_module(self) -> nn.Module:
        return _ArgmaxOutput()

    @property
    def input_dim(self) -> int:
        return self.num_categories

    @property
    def _index_moments(self) -> tuple[torch.Tensor, torch.Tensor]:
        probs = self._distribution.probs  # type: ignore[union-attr]
        k = torch.arange(self.num_categories, device=probs.device, dtype=probs.dtype)
        mean = (probs * k).sum(-1, keepdim=True)
        return mean, (probs * k.square()).sum(-1, keepdim=True) - mean.square()

    @property
    def mean(self) -> torch.Tensor:
        """The expected class index (..., 1): only for logs; the deployed choice is the argmax."""
        return self._index_moments[0]

    @property
    def std(self) -> torch.Tensor:
        """The standard deviation of the class index (..., 1): rsl_rl logs it as "Mean action std"."""
        return self._index_moments[1].clamp_min(0.0).sqrt()

    @property
    def entropy(self) -> torch.Tensor:
        return self._distribution.entropy()  # type: ignore[union-attr]

    @property
    def params(self) -> tuple[torch.Tensor, ...]:
        return (self._distribution.logits,)  # type: ignore[union-attr]  (normalised: log-probabilities)

    def log_prob(self, outputs: torch.Tensor) -> torch.Tensor:
        return self._distribution.log_prob(outputs.squeeze(-1).round().long())  # type: ignore[union-attr]

    def kl_divergence(self, old_params: tuple[torch.Tensor, ...], new_params: tuple[torch.Tensor, ...]) -> torch.Tensor:
        old = Categorical(logits=old_params[0], validate_args=False)
        new = Categorical(logits=new_params[0], validate_args=False)
        return torch.distributions.kl_divergence(old, new)

    def init_mlp_weights(self, mlp: nn.Module) -> None:
        last = mlp[-1]
        with torch.no_grad():
            last.weight.mul_(HEAD_INIT_SCALE)
            last.bias.zero_()


class _ArgmaxOutput(nn.Module):
    """Exportable: the class index of the largest logit, shape (..., 1)."""

    def forward(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return mlp_output.argmax(dim=-1, keepdim=True).float()
