"""The vectorised π_G training env: LocomotionEnv with the shipped π_L frozen inside, behind rsl_rl's VecEnv.

One π_G step, for N robots (Methods "Gait Selection Policy"):
    o_G(t) = [s, β_G, v_cmd, v̇_cmd, Γ*_{t−1}]  ->  π_G  ->  Γ*_t
    ``policy_ratio`` control ticks (default 1: π_G at the 100 Hz control rate, as the paper):
        o_L -> frozen π_L -> q*  ->  LocomotionEnv.step (physics, estimator, BGS with Γ*_t)
    r_G from lta_policies.gait_rewards, each metric the mean of its ticks.
Γ*_t enters the scheduler on the next control tick: the scheduler of tick t has already run when
β_G(t), which o_G(t) holds, exists. The velocity command follows Supplementary Table 4 (v_x, ω_z,
each reached over t_acc, so v̇_cmd is known exactly) with a share of zero commands, where only
the stand gait is right. Terrain: ``mixed`` (ours) puts each episode on a band of the
"curriculum" field drawn uniformly from flat to h3's roughness; any lta_sim terrain also works.
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from lta_bgs.gaits import NAMES, NUM_GAITS, STAND
from lta_policies import SHIPPED_LOCOMOTION_POLICY, gait_rewards
from lta_policies.commands import still_rows
from lta_policies.curriculum import TerrainCurriculum
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig, RandomizationConfig
from lta_policies.gait_observation import command_rate, gait_from_logits, gait_observation, non_finite_gait_terms
from lta_policies.metrics import TickMetrics
from lta_policies.policy_file import load_policy
from lta_core import constants as C
from lta_sim.terrain import CURRICULUM_MAX_HEIGHTS, curriculum_level_at

# The critic's privileged observation beyond LocomotionEnv's (name, size).
GAIT_PRIVILEGED_LAYOUT = (("external_work_sum", 1), ("terrain_max_height", 1))
MIXED_TERRAIN = "mixed"
H3_LEVEL = 6   # the curriculum band as rough as h3 (0.20 m, lta_sim.terrain.CURRICULUM_MAX_HEIGHTS)


@dataclass(frozen=True)
class GaitCommandConfig:
    """π_G's commands: Supplementary Table 4, plus the resampling times and zero commands (ours)."""

    vx_range: tuple[float, float] = (0.0, 1.5)
    vy_max: float = 0.0                 # |v_y| up to this in a share ``lateral_share`` of commands
    lateral_share: float = 0.0
    yaw_rate_range: tuple[float, float] = (-1.0, 1.0)
    accel_time_range: tuple[float, float] = (0.0, 0.5)      # t_acc
    command_period_range: tuple[float, float] = (1.0, 4.0)
    # Share of commands that are zero in v and ω: r_stand asks for the stand gait only there.
    still_share: float = 0.2
    # Share of commands with ω_z = 0. With ω_z ~ U(−1, 1) alone, a slow straight command was so rare
    # that a π_G stood through Figure 5's sweep up to 0.33 m/s (session 13, iteration 650).
    straight_share: float = 0.0
    # Share of commands with v_x ~ U(0, slow_vx_max) instead (ours). Straight and slow together were
    # still so rare (2.5 % of commands) that π_G stood through 0.08-0.17 m/s (session 13, uni).
    slow_share: float = 0.0
    slow_vx_max: float = 0.5

    def __post_init__(self) -> None:
        for name in ("lateral_share", "still_share", "straight_share", "slow_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {getattr(self, name)}")


class GaitTaskCommands:
    """A command source for LocomotionEnv (lta_policies.commands' interface): v_cmd ramps to each
    new target over t_acc, ``v_dot`` is its rate, and the gait is the one π_G chose (``selected``)."""

    def __init__(self, num_envs: int, dt: float, rng: np.random.Generator, cfg: GaitCommandConfig) -> None:
        self.cfg, self.dt, self.rng = cfg, dt, rng
        n = num_envs
        self.v_cmd, self.v_dot = np.zeros((n, 3)), np.zeros((n, 3))
        self.v_from, self.v_to = np.zeros((n, 3)), np.zeros((n, 3))
        self.ramp_start, self.ramp_time = np.zeros(n), np.ones(n)
        self.next_command_time = np.zeros(n)
        self.selected = np.full(n, STAND)

    def reset(self, ids: np.ndarray) -> None:
        self.v_cmd[ids] = self.v_dot[ids] = self.v_from[ids] = self.v_to[ids] = 0.0
        self.next_command_time[ids] = 0.0
        self.selected[ids] = STAND   # a new episode starts in the scheduler's reset gait

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cc, rng = self.cfg, self.rng
        new = t >= self.next_command_time
        if new.any():
            ids = np.flatnonzero(new)
            k = len(ids)
            target = np.stack([rng.uniform(*cc.vx_range, k),
                               rng.uniform(-cc.vy_max, cc.vy_max, k) * (rng.random(k) < cc.lateral_share),
                               rng.uniform(*cc.yaw_rate_range, k)], axis=1)
            slow = rng.random(k) < cc.slow_share
            target[slow, 0] = rng.uniform(0.0, min(cc.slow_vx_max, cc.vx_range[1]), int(slow.sum()))
            target[rng.random(k) < cc.straight_share, 2] = 0.0
            target[rng.random(k) < cc.still_share] = 0.0
            self.v_from[ids] = self.v_cmd[ids]
            self.v_to[ids] = target
            self.ramp_start[ids] = t[ids]
            # A step in one tick at t_acc = 0 (Table 4's minimum), as RandomCommands does.
            self.ramp_time[ids] = np.maximum(rng.uniform(*cc.accel_time_range, k), self.dt)
            self.next_command_time[ids] = t[ids] + rng.uniform(*cc.command_period_range, k)
        # New arrays each call: what the env holds from the last tick does not change under it.
        self.v_cmd = self._ramp(t)
        # v̇_cmd as the deployed node knows it: the step from the last tick's command (the ramp a
        # tick earlier; a new target starts from that very command). Time-based, so a second call
        # in the same tick (the env's, after a reset) gives the same rate.
        self.v_dot = command_rate(self.v_cmd, self._ramp(t - self.dt), self.dt)
        return self.v_cmd, self.selected.copy()

    def _ramp(self, t: np.ndarray) -> np.ndarray:
        progress = np.clip((t - self.ramp_start)[:, None] / self.ramp_time[:, None], 0.0, 1.0)
        return self.v_from + progress * (self.v_to - self.v_from)


class RandomTerrainLevels(TerrainCurriculum):
    """``mixed`` terrain (ours): each new episode on a band of the curriculum field drawn uniformly
    from levels 0 (flat) to ``max_level`` (6: as rough as h3), whatever the last one did."""

    def __init__(self, levels: np.ndarray, rng: np.random.Generator, max_level: int = H3_LEVEL) -> None:
        if not 0 <= max_level < len(CURRICULUM_MAX_HEIGHTS):
            raise ValueError(f"max_level must lie in [0, {len(CURRICULUM_MAX_HEIGHTS) - 1}], got {max_level}")
        self.rng, self.max_level = rng, max_level
        self.levels = np.array(levels)
        self.held_flat = np.zeros(len(self.levels), dtype=bool)   # none: every robot draws its band

    def update(self, ids: np.ndarray, *episode_record) -> None:
        """Robots ``ids`` finished an episode; how it went (falls, errors) does not matter here."""
        self.levels[ids] = self.rng.integers(0, self.max_level + 1, len(ids))


@dataclass(frozen=True)
class GaitEnvConfig:
    num_envs: int = 256
    threads: int = 2
    seed: int = 0
    episode_seconds: float = 10.0
    # "mixed" (ours, see the module docstring), "curriculum" (π_L's adaptive rule), or a terrain.
    terrain: str = MIXED_TERRAIN
    max_terrain_level: int = H3_LEVEL
    policy_ratio: int = 1                                  # control (π_L) ticks per π_G step
    locomotion_policy: str = str(SHIPPED_LOCOMOTION_POLICY)
    locomotion_variant: str = "bio"
    commands: GaitCommandConfig = field(default_factory=GaitCommandConfig)
    rewards: gait_rewards.GaitRewardConfig = field(default_factory=gait_rewards.GaitRewardConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    device: str = "cpu"

    def __post_init__(self) -> None:
        if self.policy_ratio < 1:
            raise ValueError(f"policy_ratio must be >= 1, got {self.policy_ratio}")
        if self.num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {self.num_envs}")


class GaitEnv:
    """rsl_rl VecEnv (v5) for π_G. Observation groups: "policy" (o_G) and "privileged".

    The action is one entry per robot, the gait id (lta_policies.gait_distribution)."""

    def __init__(self, cfg: GaitEnvConfig = GaitEnvConfig()) -> None:
        self.cfg = cfg
        self.num_envs = n = cfg.num_envs
        self.num_actions = 1
        self.device = torch.device(cfg.device)
        self.ratio = cfg.policy_ratio
        # The frozen π_L: an inference module outside PPO's optimiser, never in train mode.
        self.pi_L = load_policy(Path(cfg.locomotion_policy), cfg.locomotion_variant).requires_grad_(False).eval()
        self.commands = GaitTaskCommands(n, C.CONTROL_DT, np.random.default_rng([cfg.seed, 2]), cfg.commands)
        terrain = "curriculum" if cfg.terrain == MIXED_TERRAIN else cfg.terrain
        self.loco = LocomotionEnv(LocomotionEnvConfig(
            num_envs=n, variant=cfg.locomotion_variant, threads=cfg.threads, seed=cfg.seed,
            episode_seconds=cfg.episode_seconds, terrain=terrain, randomization=cfg.randomization,
            stance_feet=self.pi_L.stance_feet),
            commands=self.commands)
        if cfg.terrain == MIXED_TERRAIN:
            # The first episodes stand where LocomotionEnv spawned them (levels 0-3); later ones
            # on levels drawn over the whole range.
            self.loco.curriculum = RandomTerrainLevels(self.loco.curriculum.levels,
                                                       np.random.default_rng([cfg.seed, 3]), cfg.max_terrain_level)
        self.dt = self.loco.dt * self.ratio
        self.max_episode_length = int(np.ceil(self.loco.max_episode_length / self.ratio))
        self.metrics = TickMetrics(self.loco.reference.phase[:, 0])
        self.last_gait = np.full(n, STAND)
        self.episode_sums: dict[str, np.ndarray] = defaultdict(lambda: np.zeros(n))
        self.episode_steps = np.zeros(n)
        self.timing: dict[str, float] = defaultdict(float)
        self.last_metrics: dict[str, np.ndarray] = {}   # the last π_G step's metrics (evaluation)
        self.observations = self._observe()

    # --- VecEnv ---------------------------------------------------------------------------------
    @property
    def episode_length_buf(self) -> torch.Tensor:
        """π_G steps into each episode (LocomotionEnv counts control ticks)."""
        return self.loco.episode_length_buf // self.ratio

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        self.loco.episode_length_buf = torch.as_tensor(value, dtype=torch.long) * self.ratio

    def get_observations(self) -> TensorDict:
        return self.observations

    def step(self, actions: torch.Tensor):
        t0 = time.perf_counter()
        n, loco = self.num_envs, self.loco
        gait = np.clip(np.rint(actions.detach().cpu().numpy().reshape(n, -1)[:, 0]), 0, NUM_GAITS - 1).astype(int)
        still = still_rows(loco.v_cmd)       # the command π_G saw
        changed = gait != self.last_gait
        self.commands.selected[:] = gait
        sums = defaultdict(lambda: np.zeros(n))
        ticks, cot_ticks = np.zeros(n), np.zeros(n)
        live = np.ones(n, dtype=bool)
        fell, timed_out = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        pi_l_time = 0.0
        for _ in range(self.ratio):
            t1 = time.perf_counter()
            with torch.inference_mode():
                action_l = self.pi_L(loco.observations["policy"])
            pi_l_time += time.perf_counter() - t1
            _, _, done, extras = loco.step(action_l)
            for name, value in self._tick_metrics().items():
                defined = live & np.isfinite(value)
                sums[name] += np.where(defined, value, 0.0)
                if name == "cot":
                    cot_ticks += defined
            ticks += live
            done, time_out = done.numpy(), extras["time_outs"].numpy()
            fell |= live & done & ~time_out
            timed_out |= live & time_out
            if done.any():
                ids = np.flatnonzero(done)
                self.metrics.reset(ids, loco.reference.phase[ids, 0])
            live &= ~done
        t2 = time.perf_counter()
        metrics = {name: sums[name] / ticks for name in ("torque_saturation", "contact_error", "external_work")}
        with np.errstate(invalid="ignore", divide="ignore"):
            metrics["cot"] = np.where(cot_ticks > 0, sums["cot"] / cot_ticks, np.nan)
        cfg = self.cfg.rewards
        r_g, terms = gait_rewards.gait_reward(sums["velocity"] / ticks, gait, still, changed, metrics, cfg)
        bad = [name for name, value in terms.items() if not np.isfinite(value).all()]
        if bad:
            raise FloatingPointError(f"non-finite π_G reward term(s): {', '.join(bad)}")
        reward = r_g * self.dt - cfg.fall_penalty * fell
        done = fell | timed_out
        self.last_gait = np.where(done, STAND, gait)
        self.last_metrics = metrics
        log = self._episode_log(done, fell, terms, metrics, gait)
        self.observations = self._observe()
        t3 = time.perf_counter()
        self.timing["pi_L"] += pi_l_time
        self.timing["locomotion_env"] += t2 - t0 - pi_l_time
        self.timing["gait_reward_obs"] += t3 - t2
        extras = {"time_outs": torch.as_tensor(timed_out, device=self.device), "log": log}
        return (self.observations, torch.as_tensor(reward, dtype=torch.float32, device=self.device),
                torch.as_tensor(done, device=self.device), extras)

    # --- internals ------------------------------------------------------------------------------
    def _tick_metrics(self) -> dict[str, np.ndarray]:
        """This control tick's velocity kernel and metrics, from its record (taken before any reset:
        a robot that fell is judged on its fall, not on its respawn)."""
        record = self.loco.last_step
        truth = record.truth
        v_planar = np.concatenate([truth.base_linear_velocity_body[:, :2], truth.base_angular_velocity[:, 2:3]], axis=1)
        return {"velocity": gait_rewards.velocity_reward(v_planar, record.v_cmd, self.cfg.rewards.velocity_scale),
                **self.metrics.update(record)}

    def _terrain_height(self) -> np.ndarray:
        """(N,) the highest point of the terrain each robot is on [m]."""
        terrain = self.loco.backend.terrain
        if terrain.name == "curriculum":
            y = self.loco.truth.base_position[:, 1]
            return np.asarray(CURRICULUM_MAX_HEIGHTS)[curriculum_level_at(y)]
        return np.full(self.num_envs, terrain.max_height)

    def _observe(self) -> TensorDict:
        loco = self.loco
        policy_obs = gait_observation(loco.state.vector(), loco.reference.beta_G, loco.v_cmd, self.commands.v_dot,
                                      self.last_gait)
        bad = non_finite_gait_terms(policy_obs)
        if bad:
            raise FloatingPointError(f"non-finite π_G observation term(s): {'; '.join(bad)}")
        extra = np.stack([self.metrics.work.total, self._terrain_height()], axis=1)
        as_tensor = lambda a: torch.as_tensor(a, dtype=torch.float32, device=self.device)  # noqa: E731
        privileged = torch.cat([loco.observations["privileged"].to(self.device), as_tensor(extra)], dim=1)
        return TensorDict({"policy": as_tensor(policy_obs), "privileged": privileged}, batch_size=[self.num_envs])

    def _episode_log(self, done: np.ndarray, fell: np.ndarray, terms: dict, metrics: dict,
                     gait: np.ndarray) -> dict[str, float]:
        for name, value in terms.items():
            self.episode_sums[name] += value
        for name, value in metrics.items():
            self.episode_sums[f"metric_{name}"] += np.nan_to_num(value, nan=0.0)
        self.episode_steps += 1
        log = {f"/gait_usage/{NAMES[g]}": float(np.mean(gait == g)) for g in range(NUM_GAITS)}
        if done.any():
            steps = np.maximum(self.episode_steps[done], 1)
            log.update({f"/episode/{k}": float((v[done] / steps).mean()) for k, v in self.episode_sums.items()})
            log["/episode/fall_rate"] = float(fell[done].mean())
            for v in self.episode_sums.values():
                v[done] = 0.0
            self.episode_steps[done] = 0
        return log


def evaluate_gait_policy(actor, cfg: GaitEnvConfig, seconds: float) -> dict:
    """Run a deployed π_G (logits -> argmax) for ``seconds``: gait usage, falls, the stand share at
    zero command, the mean of each metric over the steps where it is defined, and the mean r_G."""
    env = GaitEnv(replace(cfg, episode_seconds=seconds + 1.0))
    steps = int(round(seconds / env.dt))
    usage = np.zeros(NUM_GAITS)
    still_steps = stand_when_still = 0
    fell = np.zeros(env.num_envs, dtype=bool)
    metric_values = defaultdict(list)
    reward_sum = 0.0
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(steps):
            gait = gait_from_logits(actor(obs["policy"]))
            still = still_rows(env.loco.v_cmd)
            still_steps += int(still.sum())
            stand_when_still += int((still & (gait == STAND)).sum())
            usage += np.bincount(gait, minlength=NUM_GAITS)
            obs, reward, done, extras = env.step(torch.as_tensor(gait, dtype=torch.float32)[:, None])
            fell |= done.numpy() & ~extras["time_outs"].numpy()
            reward_sum += float(reward.mean()) / env.dt
            for name, value in env.last_metrics.items():
                metric_values[name].append(value)
    env.loco.close()
    means = {}
    for name, values in metric_values.items():
        stacked = np.stack(values)
        means[name] = round(float(np.nanmean(stacked)), 4) if np.isfinite(stacked).any() else None
    return {
        "robots": env.num_envs, "seconds": seconds, "terrain": cfg.terrain, "variant": cfg.rewards.variant,
        "falls": int(fell.sum()),
        "gait_usage_pct": {NAMES[g]: round(100 * usage[g] / usage.sum(), 1) for g in range(NUM_GAITS)},
        "stand_at_zero_command_pct": round(100 * stand_when_still / still_steps, 1) if still_steps else None,
        "metrics": means,
        "mean_r_G": round(reward_sum / steps, 4),
    }
