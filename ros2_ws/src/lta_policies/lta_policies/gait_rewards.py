"""The gait-selection reward r_G (paper, Methods "Gait Selection Policy"), one pure function per term.

    r_G = w_u r_u + ψ(CoT) + ψ(τ_%) + ψ(c_avg_err) + ψ(W_ext),     w_u = 0.4
    r_u = r_vcmd + r_stand + r_smooth

The metrics come from lta_policies.metrics (Methods, "Biomechanics Gait Transition Metrics").
Variants (Figure 5a): ``uni`` uses all four metrics; ``cot``, ``tau``, ``wext`` and ``cerr`` keep
r_u and one metric. r_u is the same in every variant ("the utility reward term which all π_G
use"), so r_smooth sums all four metrics in each.

Ours, where the paper leaves it open (docs/design.md, "π_G"): each metric is divided by a scale
before ψ ("with some normalisation where appropriate"); CoT, undefined at zero commanded speed,
counts as 0 there; r_smooth sums the metrics' magnitudes (W_ext can be negative). No function
here changes any state.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from lta_bgs.gaits import STAND
from lta_policies import rewards
from lta_policies.metrics import psi

METRICS = ("cot", "torque_saturation", "contact_error", "external_work")
VARIANT_METRICS = {
    "uni": METRICS,
    "cot": ("cot",),
    "tau": ("torque_saturation",),
    "wext": ("external_work",),
    "cerr": ("contact_error",),
}
VARIANTS = tuple(VARIANT_METRICS)


@dataclass(frozen=True)
class GaitRewardConfig:
    variant: str = "uni"
    utility_weight: float = 0.4        # w_u (Gait Selection Policy)
    stand_penalty: float = -10.0       # r_stand (Gait Selection Policy)
    # r_vcmd's inner scale, as π_L's (rewards.RewardWeights.velocity_scale; the paper: 1).
    velocity_scale: float = 0.4
    # ψ(x / scale) per metric (ours). Measured with the shipped π_L on flat ground, each gait held
    # under Table 4 commands, median CoT 0.6 (trot) to 2.2 (amble), τ_% 0.06-0.08, c_err 0-0.25,
    # |W_ext| 0.4-3.6 J: at scale 1, ψ(τ_%) would be 0.99-1.00 for every gait, so τ_% is read
    # in tenths.
    cot_scale: float = 1.0
    torque_saturation_scale: float = 0.1
    contact_error_scale: float = 1.0
    external_work_scale: float = 1.0   # [J]
    fall_penalty: float = 0.0          # ours, paid once on a fall; the paper names none

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown π_G variant '{self.variant}'; valid: {', '.join(VARIANTS)}")
        for f in fields(self):
            if f.name.endswith("_scale") and not getattr(self, f.name) > 0:
                raise ValueError(f"{f.name} must be > 0, got {getattr(self, f.name)}")

    def scale(self, metric: str) -> float:
        return getattr(self, f"{metric}_scale")


def normalised_metrics(metrics: dict[str, np.ndarray], cfg: GaitRewardConfig) -> dict[str, np.ndarray]:
    """Each metric over its scale; an undefined value (CoT at zero commanded speed: NaN) is 0."""
    return {name: np.nan_to_num(np.asarray(metrics[name], dtype=float) / cfg.scale(name), nan=0.0)
            for name in METRICS}


def metric_reward(normalised: np.ndarray) -> np.ndarray:
    """ψ(x) of one normalised metric: 1 at 0, falling to 0 (r_G's metric terms, Gait Selection Policy eq.)."""
    return psi(normalised)


def velocity_reward(v_planar: np.ndarray, v_cmd: np.ndarray, scale: float) -> np.ndarray:
    """r_vcmd = ψ(‖v_B − v_cmd‖² / scale²), v = [v_x, v_y, ω_z] (eq. veltrackrew, π_L's own function)."""
    return rewards.velocity_tracking(v_planar, v_cmd, scale)


def stand_reward(gait: np.ndarray, still: np.ndarray, penalty: float) -> np.ndarray:
    """r_stand = penalty (−10) if stand is chosen while |v_cmd| > 0, or not chosen while |v_cmd| = 0; else 0."""
    return np.where((np.asarray(gait) == STAND) != np.asarray(still, bool), penalty, 0.0)


def smooth_reward(changed: np.ndarray, normalised: dict[str, np.ndarray]) -> np.ndarray:
    """r_smooth = −ψ(CoT + τ_% + c_err + |W_ext|) if Γ*_t ≠ Γ*_{t−1}, else 0 (Gait Selection Policy)."""
    total = sum(np.abs(normalised[name]) for name in METRICS)
    return np.where(np.asarray(changed, bool), -psi(total), 0.0)


def utility_reward(r_vcmd: np.ndarray, r_stand: np.ndarray, r_smooth: np.ndarray) -> np.ndarray:
    """r_u = r_vcmd + r_stand + r_smooth (Gait Selection Policy)."""
    return r_vcmd + r_stand + r_smooth


def gait_reward(r_vcmd: np.ndarray, gait: np.ndarray, still: np.ndarray, changed: np.ndarray,
                metrics: dict[str, np.ndarray], cfg: GaitRewardConfig) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """r_G = w_u r_u + Σ ψ(metric) over the variant's metrics, and every term by name.

    ``r_vcmd`` (N,) is the velocity kernel; ``gait`` (N,) the chosen Γ*_t, ``changed`` (N,)
    Γ*_t ≠ Γ*_{t−1}; ``still`` (N,) |v_cmd| = 0; ``metrics`` the raw CoT, τ_%, c_err and W_ext (N,).
    """
    x = normalised_metrics(metrics, cfg)
    terms = {"velocity": np.asarray(r_vcmd, dtype=float),
             "stand": stand_reward(gait, still, cfg.stand_penalty),
             "smooth": smooth_reward(changed, x)}
    terms["utility"] = utility_reward(terms["velocity"], terms["stand"], terms["smooth"])
    total = cfg.utility_weight * terms["utility"]
    for name in VARIANT_METRICS[cfg.variant]:
        terms[f"psi_{name}"] = metric_reward(x[name])
        total = total + terms[f"psi_{name}"]
    return total, terms
