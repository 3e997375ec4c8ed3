"""The left-right mirror of π_L's observations and actions, for rsl_rl's symmetry augmentation
(Mittal et al., "Symmetry Considerations for Learning Task Symmetric Robot Policies", ICRA 2024).

Mirroring in the robot's sagittal plane swaps FL with FR and RL with RR, negates every y
component of a vector (velocities, gravity, foot y), negates the x and z components of an
angular rate (roll and yaw), negates the hip abduction angles, rates and torques (the A1's hips
all turn about +x, the thighs and calves about +y), and negates the commanded v_y and ω_z. The
gait phases swap with their legs: the mirrored trot is trot half a cycle on, the mirrored limp
is limp on the other side.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from lta_policies.env import PRIVILEGED_LAYOUT
from lta_policies.observation import layout_terms, observation_terms
from lta_core import constants as C

LEG_MIRROR = np.array([C.LEG_NAMES.index(name) for name in ("FR", "FL", "RR", "RL")])
JOINTS = len(C.JOINTS_PER_LEG)
JOINT_MIRROR = (LEG_MIRROR[:, None] * JOINTS + np.arange(JOINTS)).ravel()
JOINT_SIGN = np.tile([-1.0 if joint == "hip" else 1.0 for joint in C.JOINTS_PER_LEG], C.NUM_LEGS)

# How each term mirrors: (index permutation within the term, sign per entry).
_KINDS = {
    "vector": (np.arange(3), np.array([1.0, -1.0, 1.0])),        # a polar vector: y flips
    "angular": (np.arange(3), np.array([-1.0, 1.0, -1.0])),      # an angular rate: roll, yaw flip
    "command": (np.arange(3), np.array([1.0, -1.0, -1.0])),      # [v_x, v_y, ω_z]
    "legs": (LEG_MIRROR, np.ones(4)),
    "legs_y": (LEG_MIRROR, -np.ones(4)),                          # a y coordinate per leg
    "joints": (JOINT_MIRROR, JOINT_SIGN),
    "scalar": (np.arange(1), np.ones(1)),
}
TERM_KINDS = {
    "beta_L.c_ref": "legs", "beta_L.p_x": "legs", "beta_L.p_y": "legs_y", "beta_L.p_z": "legs",
    "s.gravity_body": "vector", "s.q": "joints", "s.omega_body": "angular", "s.q_dot": "joints",
    "s.v_body": "vector", "s.base_height": "scalar", "s.tau": "joints", "s.contact": "legs",
    "v_cmd": "command",
    "base_linear_velocity_body": "vector", "base_angular_velocity": "angular", "gravity_body": "vector",
    "base_height": "scalar", "foot_contact": "legs", "foot_clearance": "legs", "phase": "legs",
    "kp_scale": "scalar",
}


def mirror_indices(terms: list[tuple[str, slice]]) -> tuple[np.ndarray, np.ndarray]:
    """(source column, sign) of each column of a mirrored observation laid out as ``terms``."""
    columns, signs = [], []
    for name, span in terms:
        permutation, sign = _KINDS[TERM_KINDS[name]]
        if len(permutation) != span.stop - span.start:
            raise ValueError(f"term {name} has {span.stop - span.start} values, its mirror {len(permutation)}")
        columns.append(span.start + permutation)
        signs.append(sign)
    return np.concatenate(columns), np.concatenate(signs)


def privileged_terms() -> list[tuple[str, slice]]:
    return layout_terms([("", PRIVILEGED_LAYOUT)])


class Mirror:
    """Mirrors o_L, the privileged observation and actions of one variant, as torch index ops."""

    def __init__(self, variant: str) -> None:
        self.groups = {"policy": mirror_indices(observation_terms(variant)),
                       "privileged": mirror_indices(privileged_terms())}
        self.actions = (JOINT_MIRROR, JOINT_SIGN)

    @staticmethod
    def _apply(x: torch.Tensor, spec: tuple[np.ndarray, np.ndarray]) -> torch.Tensor:
        columns, sign = spec
        return x[..., torch.as_tensor(columns, device=x.device)] * torch.as_tensor(sign, dtype=x.dtype, device=x.device)

    def observation(self, obs: TensorDict) -> TensorDict:
        return TensorDict({key: self._apply(value, self.groups[key]) for key, value in obs.items()},
                          batch_size=obs.batch_size, device=obs.device)

    def action(self, actions: torch.Tensor) -> torch.Tensor:
        """Actions are joint offsets a (q* = 0.8 a + q0, and q0 is mirror-symmetric)."""
        return self._apply(actions, self.actions)


_MIRRORS: dict[str, Mirror] = {}


def augment_with_mirror(env, obs: TensorDict | None = None, actions: torch.Tensor | None = None):
    """rsl_rl's ``data_augmentation_func``: each batch followed by its mirror image."""
    mirror = _MIRRORS.setdefault(env.cfg.variant, Mirror(env.cfg.variant))
    obs_out = None if obs is None else torch.cat([obs, mirror.observation(obs)], dim=0)
    actions_out = None if actions is None else torch.cat([actions, mirror.action(actions)], dim=0)
    return obs_out, actions_out
