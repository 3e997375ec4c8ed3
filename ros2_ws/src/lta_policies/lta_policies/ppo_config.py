"""PPO training configuration for rsl_rl 5.5.1, and export of the trained actor for deployment.

``ppo_runner_config()`` returns the nested dict that ``rsl_rl.runners.OnPolicyRunner(env, cfg, log_dir,
device)`` takes in rsl-rl-lib 5.5.1. Version 5 replaced the old ``"policy"`` (ActorCritic) entry with separate
``"actor"`` and ``"critic"`` model entries, and an ``"obs_groups"`` map. The layout is::

    {
      "num_steps_per_env", "save_interval", "obs_groups", "logger", "check_for_nan",
      "torch_compile_mode", "experiment_name", "run_name",
      "algorithm": {"class_name": "rsl_rl.algorithms:PPO", <PPO.__init__ keyword arguments>},
      "actor":  {"class_name": "rsl_rl.models:MLPModel", "hidden_dims", "activation",
                 "obs_normalization", "distribution_cfg": {"class_name": "...:GaussianDistribution",
                                                           "init_std", "std_range", "std_type", "learn_std"}},
      "critic": {"class_name": "rsl_rl.models:MLPModel", "hidden_dims", "activation", "obs_normalization"},
    }

Where the values come from (paper = Supplementary Table 3, as the project brief transcribes it. Check
those entries against the table itself):

=============================  ======================  ========
setting                        value                   source
=============================  ======================  ========
clip_param                     0.2                     paper
lam (GAE lambda)               0.95                    paper
gamma                          0.99                    paper
num_learning_epochs            4                       paper
num_mini_batches               4                       paper
learning_rate                  5e-4                    paper
optimizer                      Adam                    paper
minimum policy std             0.2                     paper (applied as ``std_range[0]``, see below)
actor / critic hidden layers   [512, 256, 128]         paper
activation                     LeakyReLU               paper (slope 0.01, torch's default: ours)
schedule                       "fixed"                 ours: the table gives one learning rate, so we
                                                       keep it fixed. rsl_rl's own default is
                                                       "adaptive" (KL target 0.01), which would change it.
entropy_coef                   0.005                   ours
value_loss_coef                1.0                     ours (rsl_rl default)
use_clipped_value_loss         True                    ours (rsl_rl default)
max_grad_norm                  1.0                     ours (rsl_rl default). It is applied to the actor and
                                                       the critic separately.
init_std                       1.0                     ours (rsl_rl default)
obs normalization              on, actor and critic    ours (``EmpiricalNormalization``, running mean/std)
asymmetric critic              actor: policy;          ours (obs groups)
                               critic: policy+privileged
save_interval / names          100, "lta_locomotion"   ours
=============================  ======================  ========

Minimum std: rsl_rl 5.5.1 has a built-in option for this. ``GaussianDistribution(std_range=(min, max))``
clamps the learnable std in every ``update()``, so sampling, log-prob, entropy and KL always use a std of at
least ``min``. The clamp has zero gradient below ``min``, though. Once the raw parameter drops under the floor,
no gradient reaches it, and the effective std stays at ``min`` even if the policy later needs more exploration.
``install_std_floor(runner)`` fixes that without patching rsl_rl. It registers a torch optimizer post-step
hook that projects the raw parameter back into ``std_range`` after every Adam step, so the gradient keeps
flowing. This is optional, because the floor itself holds either way.

Deployment: ``export_actor()`` writes the actor MLP and its observation normalizer to one small file (about
0.8 MB for 69 -> 512-256-128 -> 12). The default is a plain tensor dict that ``load_actor()`` rebuilds with
only torch (``torch.load(weights_only=True)``; TorchScript is deprecated in torch 2.13). The file needs no
rsl_rl, and this module does not import rsl_rl, so a ROS node can import ``load_actor`` from here. The deployed module takes the
*concatenation of the actor's obs groups* (here just ``"policy"``) as one ``(N, obs_dim)`` tensor and returns
the deterministic action mean, as ``OnPolicyRunner.export_policy_to_jit`` does.
"""

from __future__ import annotations

import copy
import os
from typing import Any

import torch
from torch import nn

from lta_bgs.scheduler import DEFAULT_STANCE_FEET, check_stance_feet

# Actor sees only what the robot can measure; the critic additionally sees simulator-only state.
ASYMMETRIC_OBS_GROUPS = {"actor": ["policy"], "critic": ["policy", "privileged"]}

# rsl_rl.utils.resolve_nn_activation names; "leaky_relu" is not one of them ("lrelu" is).
_ACTIVATION_ALIASES = {"leaky_relu": "lrelu"}

EXPORT_FORMAT = "lta_actor/1"


ENTROPY_COEF = 0.005   # π_L's PPO entropy bonus (ours; the table above)
LEARNING_RATE = 5e-4   # Adam's, Supplementary Table 3
MIN_STD = 0.2          # the action std's floor, Supplementary Table 3


def ppo_runner_config(
    num_steps_per_env: int,
    obs_groups: dict | None = None,
    actor_hidden: tuple[int, ...] | list[int] = (512, 256, 128),
    critic_hidden: tuple[int, ...] | list[int] = (512, 256, 128),
    activation: str = "leaky_relu",
    *,
    learning_rate: float = LEARNING_RATE,
    clip_param: float = 0.2,
    gamma: float = 0.99,
    lam: float = 0.95,
    num_learning_epochs: int = 4,
    num_mini_batches: int = 4,
    min_std: float = MIN_STD,
    max_std: float = 1e6,
    init_std: float = 1.0,
    entropy_coef: float = ENTROPY_COEF,
    value_loss_coef: float = 1.0,
    max_grad_norm: float = 1.0,
    schedule: str = "fixed",
    desired_kl: float = 0.01,
    obs_normalization: bool = True,
    save_interval: int = 100,
    experiment_name: str = "lta_locomotion",
    run_name: str = "",
    logger: str | dict = "tensorboard",
) -> dict:
    """Return the full ``train_cfg`` dict for ``rsl_rl.runners.OnPolicyRunner`` (rsl-rl-lib 5.5.1).

    Args:
        num_steps_per_env: rollout length per environment and iteration (batch = num_envs * this; make it a
            multiple of ``num_mini_batches``, because rsl_rl drops the remainder).
        obs_groups: observation-set -> observation-group lists; defaults to ``ASYMMETRIC_OBS_GROUPS``. It is
            deep-copied, because the runner rewrites ``cfg["obs_groups"]`` in place.
        activation: any ``rsl_rl.utils.resolve_nn_activation`` name, plus the alias ``"leaky_relu"``.
        schedule: ``"fixed"`` (lr stays ``learning_rate``) or ``"adaptive"`` (KL-driven, ``desired_kl``).

    ``experiment_name`` and ``run_name`` are for our training script's log-dir layout; rsl_rl only prints
    ``run_name``.
    """
    if schedule not in ("fixed", "adaptive"):
        raise ValueError(f"schedule must be 'fixed' or 'adaptive', got {schedule!r}")
    if not 0.0 < min_std <= init_std <= max_std:
        # init_std below the floor would be clamped anyway; flag it as a config mistake.
        raise ValueError(f"need 0 < min_std <= init_std <= max_std, got {min_std}, {init_std}, {max_std}")
    groups = copy.deepcopy(ASYMMETRIC_OBS_GROUPS if obs_groups is None else obs_groups)
    for key in ("actor", "critic"):
        if key not in groups:
            # Without these keys, rsl_rl silently falls back to the "policy" group, with only a warning.
            raise ValueError(f"obs_groups needs an explicit '{key}' entry, got {sorted(groups)}")
    act = _ACTIVATION_ALIASES.get(activation.lower(), activation.lower())

    return {
        "num_steps_per_env": int(num_steps_per_env),
        "save_interval": int(save_interval),
        "obs_groups": groups,
        "logger": logger,
        "check_for_nan": True,
        "torch_compile_mode": None,
        "experiment_name": experiment_name,
        "run_name": run_name,
        "algorithm": {
            "class_name": "rsl_rl.algorithms:PPO",
            "num_learning_epochs": num_learning_epochs,
            "num_mini_batches": num_mini_batches,
            "clip_param": clip_param,
            "gamma": gamma,
            "lam": lam,
            "value_loss_coef": value_loss_coef,
            "entropy_coef": entropy_coef,
            "learning_rate": learning_rate,
            "max_grad_norm": max_grad_norm,
            "optimizer": "adam",
            "use_clipped_value_loss": True,
            "schedule": schedule,
            "desired_kl": desired_kl,
            "normalize_advantage_per_mini_batch": False,
            "rnd_cfg": None,
            "symmetry_cfg": None,
        },
        "actor": {
            "class_name": "rsl_rl.models:MLPModel",
            "hidden_dims": list(actor_hidden),
            "activation": act,
            "obs_normalization": obs_normalization,
            "distribution_cfg": {
                "class_name": "rsl_rl.modules:GaussianDistribution",
                "init_std": init_std,
                "std_range": (min_std, max_std),
                "std_type": "scalar",
                "learn_std": True,
            },
        },
        "critic": {
            "class_name": "rsl_rl.models:MLPModel",
            "hidden_dims": list(critic_hidden),
            "activation": act,
            "obs_normalization": obs_normalization,
        },
    }


def install_std_floor(runner: Any):
    """Keep the actor's raw std parameter inside its ``std_range`` after each optimizer step.

    This uses ``torch.optim.Optimizer.register_step_post_hook``, a public torch API, so rsl_rl needs no patch.
    The hook survives ``runner.load()``, which only loads state into the same optimizer object. It returns the
    hook handle (``.remove()`` to undo). The floor comes from the distribution's ``std_range``, so the config
    is the only place it is set.
    """
    dist = runner.alg.get_policy().distribution
    if dist is None or not hasattr(dist, "std_type"):
        raise TypeError("install_std_floor needs a GaussianDistribution actor")

    def _project(*_args, **_kwargs) -> None:
        with torch.no_grad():
            if dist.std_type == "scalar":
                dist.std_param.clamp_(dist.std_range[0], dist.std_range[1])
            else:
                dist.log_std_param.clamp_(dist.log_std_range[0], dist.log_std_range[1])

    _project()  # also fix an init_std below the floor
    return runner.alg.optimizer.register_step_post_hook(_project)


# --------------------------------------------------------------------------------------------------------
# Deployment export (no rsl_rl needed to load)
# --------------------------------------------------------------------------------------------------------

# The deployed actor's activation, as rsl_rl builds it: LeakyReLU (the paper's), torch's slope.
_ACTIVATIONS = {"LeakyReLU": nn.LeakyReLU}
_RSL_ACTIVATIONS = {"lrelu": ("LeakyReLU", 0.01)}


class DeployedActor(nn.Module):
    """Normalizer + MLP: ``mlp((obs - mean) / (std + eps))``, the same arithmetic as rsl_rl's export."""

    def __init__(self, layer_dims: list[int], activation: str, act_param: float, obs_eps: float,
                 obs_groups: list[str], stance_feet: str = DEFAULT_STANCE_FEET) -> None:
        super().__init__()
        # The scheduler's BGSParams.stance_feet this π_L observed in training: its β_L's meaning.
        self.stance_feet = check_stance_feet(stance_feet)
        self.obs_dim = int(layer_dims[0])
        self.num_actions = int(layer_dims[-1])
        self.obs_eps = float(obs_eps)
        if not obs_groups:
            raise ValueError("obs_groups must name at least one group")
        self.obs_groups = [str(g) for g in obs_groups]  # TorchScript infers List[str] from the value
        self.register_buffer("obs_mean", torch.zeros(self.obs_dim))
        self.register_buffer("obs_std", torch.ones(self.obs_dim))
        layers: list[nn.Module] = []
        for i, (d_in, d_out) in enumerate(zip(layer_dims[:-1], layer_dims[1:])):
            layers.append(nn.Linear(d_in, d_out))
            if i < len(layer_dims) - 2:
                if activation not in _ACTIVATIONS:
                    raise ValueError(f"unsupported activation {activation!r}; the actor uses LeakyReLU")
                layers.append(_ACTIVATIONS[activation](act_param))
        # Same indices as rsl_rl's MLP (Linear at 0, 2, 4, ...), so its state-dict keys map one to one.
        self.mlp = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mlp((obs - self.obs_mean) / (self.obs_std + self.obs_eps))


def _actor_state(src: Any) -> tuple[dict, str | None, float]:
    """Return (actor state dict, torch activation class name or None, its parameter) from any source."""
    if isinstance(src, (str, os.PathLike)):
        src = torch.load(src, map_location="cpu", weights_only=True)  # runner checkpoints are plain tensors/dicts
    if isinstance(src, dict):  # an OnPolicyRunner checkpoint (model_<it>.pt)
        return src["actor_state_dict"], None, 0.0
    policy = src.alg.get_policy() if hasattr(src, "alg") else src  # runner or MLPModel
    if getattr(policy, "is_recurrent", False) or hasattr(policy, "cnns"):
        raise TypeError("export_actor supports rsl_rl MLPModel actors only")
    dist = getattr(policy, "distribution", None)
    if dist is not None and type(dist).__name__ != "GaussianDistribution":
        raise TypeError(f"export_actor needs a mean-output (Gaussian) actor, got {type(dist).__name__}")
    act = next((m for m in policy.mlp if not isinstance(m, nn.Linear)), None)
    name = type(act).__name__ if act is not None else "Identity"
    param = float(getattr(act, "negative_slope", getattr(act, "alpha", 0.0)))
    return policy.state_dict(), name, param


def export_actor(runner_or_policy: Any, path: str | os.PathLike | None, activation: str = "leaky_relu", obs_groups: list[str] | None = None,
                 obs_eps: float = 1e-2, variant: str | None = None, stance_feet: str | None = None) -> DeployedActor:
    """Write the actor MLP and its observation normalizer to ``path`` for deployment. Returns the module
    (``path`` None: only build it, e.g. to evaluate a checkpoint).

    ``runner_or_policy`` may be an ``OnPolicyRunner``, its ``alg.get_policy()`` (an ``MLPModel``), or a
    runner checkpoint (a path or loaded dict). A checkpoint does not record the activation or the obs
    groups, so pass ``activation`` / ``obs_groups`` for it; they are read from the model otherwise.
    ``obs_eps`` is read from the model's ``EmpiricalNormalization`` when there is one; for a checkpoint it must
    match that (1e-2 in rsl_rl 5.5.1). ``variant`` (a π_L's: bio, no_beta, no_se) is recorded in the
    file as ``"variant"`` when given (``policy_file.policy_variant`` reads it); files without it still load.
    ``stance_feet`` (the training scheduler's ``BGSParams.stance_feet``) is recorded as ``"stance_feet"`` when
    given; a file without it was trained with "base", every π_L's before the option existed.
    """
    state, act_name, act_param = _actor_state(runner_or_policy)
    if act_name is None:
        act_name, act_param = _RSL_ACTIVATIONS[_ACTIVATION_ALIASES.get(activation.lower(), activation.lower())]
    policy = runner_or_policy.alg.get_policy() if hasattr(runner_or_policy, "alg") else runner_or_policy
    if obs_groups is None:
        obs_groups = list(getattr(policy, "obs_groups", ["policy"]))  # MLPModel.obs_groups: the actor's groups
    obs_eps = float(getattr(getattr(policy, "obs_normalizer", None), "eps", obs_eps))
    linear = sorted(int(k.split(".")[1]) for k in state if k.startswith("mlp.") and k.endswith(".weight"))
    dims = [state[f"mlp.{linear[0]}.weight"].shape[1]] + [state[f"mlp.{i}.weight"].shape[0] for i in linear]
    actor = DeployedActor(dims, act_name, act_param, obs_eps, obs_groups, stance_feet or DEFAULT_STANCE_FEET)
    # Linear layers sit at even indices in both, so the keys match directly
    actor.mlp.load_state_dict({k[len("mlp."):]: v for k, v in state.items() if k.startswith("mlp.")})
    if "obs_normalizer._mean" in state:
        actor.obs_mean.copy_(state["obs_normalizer._mean"].reshape(-1))
        actor.obs_std.copy_(state["obs_normalizer._std"].reshape(-1))
    else:  # obs_normalization=False: identity
        actor.obs_eps = 0.0
    actor = actor.cpu().eval()
    if path is None:
        return actor

    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    std_key = next((k for k in state if k.startswith("distribution.")), None)
    torch.save({
        "format": EXPORT_FORMAT,
        "layer_dims": dims,
        "activation": act_name,
        "activation_param": act_param,
        "obs_eps": actor.obs_eps,
        "obs_groups": list(obs_groups),
        "state_dict": {k: v.detach().clone() for k, v in actor.state_dict().items()},
        # training-time exploration std, for reference only; the deployed actor outputs the mean
        "train_std": state[std_key].detach().clone() if std_key else None,
        **({"variant": variant} if variant is not None else {}),
        **({"stance_feet": stance_feet} if stance_feet is not None else {}),
    }, path)
    return actor


def load_actor(path: str | os.PathLike, map_location: str = "cpu") -> nn.Module:
    """Load an ``export_actor`` file with torch alone. Input ``(N, obs_dim)``, output ``(N, num_actions)``.

    It exposes ``.obs_dim``, ``.num_actions``, ``.obs_groups`` (concatenate those groups in order) and
    ``.stance_feet`` (the scheduler setting its inputs were trained with).
    """
    return actor_from_export(torch.load(path, map_location=map_location, weights_only=True), path)


def actor_from_export(blob: dict, source) -> nn.Module:
    """``load_actor`` of an ``export_actor`` file already loaded (``blob``) from ``source``."""
    if blob.get("format") != EXPORT_FORMAT:
        raise ValueError(f"{source}: not an {EXPORT_FORMAT} file")
    actor = DeployedActor(blob["layer_dims"], blob["activation"], blob["activation_param"], blob["obs_eps"],
                          blob["obs_groups"], blob.get("stance_feet", DEFAULT_STANCE_FEET))
    actor.load_state_dict(blob["state_dict"])
    return actor.eval()
