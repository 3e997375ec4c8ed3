"""o_G, the gait-selection policy's observation and action: one definition for the training env
and the node.

o_G = [s (50), β_G (10), v_cmd (3), v̇_cmd (3), Γ*_{t−1} (8, one-hot)] ∈ R^74 (Methods, "Gait
Selection Policy"; the paper says R^66, see docs/design.md "π_G"). β_G = [c_ref, p_z_ref,
Ω_stab, κ] is ``lta_bgs.scheduler.GaitOutput.beta_G``.

π_G's action is a categorical choice among the eight gaits: the deployed network outputs eight
logits and the gait is their argmax (``gait_from_logits``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NUM_GAITS, STAND
from lta_estimator.estimator import STATE_LAYOUT
from lta_policies.observation import layout_terms, non_finite_layout_terms

BETA_G_LAYOUT = (("c_ref", 4), ("p_z", 4), ("omega_stab", 1), ("kappa", 1))   # GaitOutput.beta_G
GAIT_COMMAND_LAYOUT = (("v_cmd", 3), ("v_dot_cmd", 3), ("last_gait", NUM_GAITS))
GAIT_OBS_GROUPS = [("s", STATE_LAYOUT), ("beta_G", BETA_G_LAYOUT), ("", GAIT_COMMAND_LAYOUT)]
GAIT_OBS_DIM = sum(size for _, layout in GAIT_OBS_GROUPS for _, size in layout)


def one_hot_gaits(gait: np.ndarray) -> np.ndarray:
    """(N,) gait ids -> (N, 8) one-hot rows."""
    return np.eye(NUM_GAITS)[np.asarray(gait, dtype=int)]


def gait_observation(state: np.ndarray, beta_g: np.ndarray, v_cmd: np.ndarray, v_dot_cmd: np.ndarray,
                     last_gait: np.ndarray) -> np.ndarray:
    """(N, 50), (N, 10), (N, 3), (N, 3), (N,) gait ids -> (N, 74)."""
    return np.concatenate([state, beta_g, v_cmd, v_dot_cmd, one_hot_gaits(last_gait)], axis=1)


def gait_observation_terms() -> list[tuple[str, slice]]:
    """(name, columns) of each term of o_G, in order: "s.gravity_body", ..., "beta_G.kappa", "last_gait"."""
    return layout_terms(GAIT_OBS_GROUPS)


def non_finite_gait_terms(observation: np.ndarray) -> list[str]:
    """The terms of o_G (N, 74) holding NaN or inf, each with the first robots it is in."""
    return non_finite_layout_terms(observation, gait_observation_terms())


def gait_from_logits(logits: torch.Tensor | np.ndarray) -> np.ndarray:
    """(N, 8) logits -> (N,) gait ids: the deterministic choice of a deployed π_G."""
    return np.asarray(torch.as_tensor(logits).argmax(dim=-1), dtype=int)


def load_gait_policy(path: Path):
    """The deployed π_G of ``path`` (obs (N, 74) -> logits (N, 8)); ValueError in one line when it
    cannot serve."""
    from lta_policies.ppo_config import load_actor

    if not path.is_file():
        raise ValueError(f"no π_G file {path}")
    try:
        actor = load_actor(path)
    except Exception as error:  # noqa: BLE001  (as policy_file.load_policy: any damage means "not a π_G file")
        first_line = (str(error).strip().splitlines() or [""])[0]
        raise ValueError(f"{path} is not a π_G deployment file ({type(error).__name__}: {first_line})") from error
    if actor.obs_dim != GAIT_OBS_DIM:
        raise ValueError(f"{path} takes {actor.obs_dim} inputs; o_G has {GAIT_OBS_DIM}")
    if actor.num_actions != NUM_GAITS:
        raise ValueError(f"{path} gives {actor.num_actions} outputs; π_G chooses among {NUM_GAITS} gaits")
    return actor


# --- π_G deployed: one decision, its cadence and v̇_cmd, shared by the replays and the node --------
def command_rate(v_cmd: np.ndarray, v_before: np.ndarray, interval) -> np.ndarray:
    """v̇_cmd as a deployed π_G can know it: the step from the command before over the interval
    between the two (a teleop Twist has no future). GaitEnv (training), the replays (gait_protocols)
    and the gait selector node all use it."""
    return (np.asarray(v_cmd, dtype=float) - np.asarray(v_before, dtype=float)) / interval


def chooses_at(tick: int, ratio: int) -> bool:
    """Whether π_G, trained at ``ratio`` control ticks per step, chooses after control tick ``tick``
    (0, ratio, 2 ratio, ...: GaitEnv's step boundaries)."""
    return tick % ratio == 0


def choose_gaits(actor, state: np.ndarray, beta_g: np.ndarray, v_cmd: np.ndarray, v_dot_cmd: np.ndarray,
                 last_gait: np.ndarray, label: str = "π_G") -> np.ndarray:
    """One π_G decision for N rows: o_G (gait_observation) -> logits -> argmax, (N,) gait ids.
    FloatingPointError naming the terms when o_G is not finite."""
    obs = gait_observation(state, beta_g, v_cmd, v_dot_cmd, last_gait)
    bad = non_finite_gait_terms(obs)
    if bad:
        raise FloatingPointError(f"non-finite o_G term(s) for {label}: {'; '.join(bad)}")
    with torch.inference_mode():
        return gait_from_logits(actor(torch.as_tensor(obs, dtype=torch.float32)))


class DeployedGaitChoice:
    """π_G for one robot tick by tick (the gait selector node's core; no ROS), in GaitEnv's order:
    o_G(t) = [s(t), β_G(t), v_cmd(t), v̇_cmd(t), Γ*_{t−1}] is complete once the scheduler has built
    β_G(t) (tick t's GaitReference), and π_G's Γ*_t is the gait of tick t + 1. Γ*_{t−1} is the
    gait the scheduler was asked for on tick t: π_G's own choice, unless the override, the script
    or the stand hold won (as in GaitEnv, where it is always the gait that entered the scheduler).
    Ticks are integer nanoseconds (the header stamps). Per tick t:

    - ``gait``: π_G's latest choice (stand at an episode's start), the learned gait of tick t;
      ``waiting_for(t)``: that choice still needs the β_G of the tick before (lockstep waits);
    - ``answered(t, s, v_cmd, gait)``: the node answered tick t with this gait; returns v̇_cmd(t);
    - ``observe(t, β_G)``: tick t's β_G is in; π_G chooses on its steps (``chooses_at``).
    """

    def __init__(self, actor, ratio: int, dt_ns: int) -> None:
        if ratio < 1:
            raise ValueError(f"policy_ratio must be >= 1, got {ratio}")
        self.actor, self.ratio, self.dt_ns = actor, ratio, dt_ns
        self.new_episode()

    def new_episode(self) -> None:
        self.gait = STAND                        # the scheduler's reset gait, as GaitEnv's Γ*_{−1}
        self.last_tick: int | None = None        # the tick answered last in this episode
        self.last_command = np.zeros(3)
        self.pending: tuple | None = None        # (s, v_cmd, v̇_cmd, gait) of last_tick, until its β_G is in

    def waiting_for(self, t: int) -> bool:
        return self.pending is not None and self.last_tick is not None and self.last_tick < t

    def answered(self, t: int, state: np.ndarray, v_cmd: np.ndarray, gait: int) -> np.ndarray:
        """(50,) s(t), (3,) v_cmd(t) and the gait asked for on tick t -> (3,) v̇_cmd(t), zero on an
        episode's first tick."""
        v_cmd = np.asarray(v_cmd, dtype=float)
        v_dot = (np.zeros(3) if self.last_tick is None or t <= self.last_tick
                 else command_rate(v_cmd, self.last_command, (t - self.last_tick) * 1e-9))
        self.last_tick, self.last_command = t, v_cmd
        self.pending = (np.asarray(state, dtype=float), v_cmd, v_dot, int(gait))
        return v_dot

    def observe(self, t: int, beta_g: np.ndarray) -> int | None:
        """(10,) β_G(t) in: π_G's new choice, or None (not the tick answered last, already seen, or
        not a π_G step). FloatingPointError naming the terms when o_G is not finite (the choice stays)."""
        if self.pending is None or t != self.last_tick:
            return None
        (state, v_cmd, v_dot, gait), self.pending = self.pending, None
        if not chooses_at(int(round(t / self.dt_ns)), self.ratio):
            return None
        self.gait = int(choose_gaits(self.actor, state[None], np.asarray(beta_g, dtype=float)[None], v_cmd[None],
                                     v_dot[None], np.array([gait]))[0])
        return self.gait
