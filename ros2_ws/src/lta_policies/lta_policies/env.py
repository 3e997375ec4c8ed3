"""The vectorised π_L training env: the nodes' own cores, batched, behind rsl_rl's VecEnv.

One step, per control tick, for N robots (Methods "Policy Training", "Locomotion Policy"):
    q* = ACTION_SCALE a + NOMINAL_Q  ->  MujocoBackend.step (PD inside MuJoCo)
    sigma + Table 4 noise  ->  StateEstimator  ->  s            (``no_se``: simulator truth)
    v_cmd, Γ, s  ->  GaitScheduler  ->  β_L
    o_L = [β_L, s, v_cmd] (69; ``no_beta``: [c_ref, s, v_cmd], 57); r_L from lta_policies.rewards.
The critic also sees privileged simulator truth (an asymmetric critic; the deployed actor's
inputs are unchanged). Training is on flat ground only, as the paper trains π_L; evaluation can
put the robots on any terrain.
"""

from __future__ import annotations

import copy
import time
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict

from lta_bgs.scheduler import DEFAULT_STANCE_FEET, BGSParams, GaitOutput, GaitScheduler
from lta_estimator.estimator import STATE_SOURCES, TRUTH, EstimatedState, StateEstimator, truth_state
from lta_estimator.noise import add_sensor_noise
from lta_policies import rewards
from lta_policies.commands import CommandConfig, RandomCommands, ScriptedCommands, Step
from lta_policies.curriculum import TerrainCurriculum
from lta_policies.metrics import axis_errors, contact_error, stability_error, velocity_error
from lta_policies.observation import VARIANTS, joint_targets, locomotion_observation, non_finite_terms
from lta_core import constants as C
from lta_sim.backend import MujocoBackend
from lta_sim.terrain import CURRICULUM_MAX_HEIGHTS, FRACTAL_MAX_HEIGHT
from lta_core.state import GroundTruth, SensorData, merge_rows

HIP_JOINTS = np.arange(0, C.NUM_JOINTS, 3)
# The curriculum bands rougher than h1, where LocomotionEnvConfig.rough_speed_limit holds.
SPEED_LIMITED_LEVELS = np.asarray(CURRICULUM_MAX_HEIGHTS) > FRACTAL_MAX_HEIGHT["h1"]
# The critic's privileged observation, in order (name, size); lta_policies.symmetry mirrors it.
PRIVILEGED_LAYOUT = (("base_linear_velocity_body", 3), ("base_angular_velocity", 3), ("gravity_body", 3),
                     ("base_height", 1), ("foot_contact", 4), ("foot_clearance", 4), ("phase", 4),
                     ("kp_scale", 1))


@dataclass(frozen=True)
class RandomizationConfig:
    """Supplementary Table 4 domain randomisation."""

    # mu = clip(0.6 + 0.5 N(0, 1), 0.4, 1); m_B offset = clip(N(0, 1), -1, 3) kg;
    # Kp, Kd scaled by clip(1 + 0.05 N(0, 1), 0.9, 1.1).
    friction_mean: float = 0.6
    friction_std: float = 0.5
    friction_range: tuple[float, float] = (0.4, 1.0)
    trunk_mass_std: float = 1.0
    trunk_mass_range: tuple[float, float] = (-1.0, 3.0)
    gain_std: float = 0.05
    gain_range: tuple[float, float] = (0.9, 1.1)
    init_q_range: float = 0.1          # initial joints: NOMINAL_Q + U(-r, r) (ours; Table 4 names it only)
    sensor_noise_scale: float = 1.0


@dataclass(frozen=True)
class LocomotionEnvConfig:
    num_envs: int = 256
    variant: str = "bio"
    threads: int = 2
    seed: int = 0
    episode_seconds: float = 10.0
    # The paper trains π_L on flat ground only (Policy Training); "curriculum" (ours) spawns each
    # robot on a band of the roughness its record has earned (lta_policies.curriculum).
    terrain: str = "flat"
    # With "curriculum": the share of robots held on its flat band (lta_policies.curriculum; ours).
    flat_share: float = 0.0
    # With "curriculum": |v_x| [m/s] a robot on a band rougher than h1 is commanded at most (ours;
    # None: no cap). A blind π_L asked to run on rough bands learns there that running falls, and
    # then runs slowly everywhere (session 11: top speed 1.0-1.6 m/s of 2.5, from one checkpoint to
    # the next). Up to h1 the top speeds stay: issue 12 asks for stops from 2.5 m/s there.
    rough_speed_limit: float | None = None
    commands: CommandConfig = field(default_factory=CommandConfig)
    randomization: RandomizationConfig = field(default_factory=RandomizationConfig)
    weights: rewards.RewardWeights = field(default_factory=rewards.RewardWeights)
    target_height: float = C.NOMINAL_BASE_HEIGHT
    device: str = "cpu"
    # Evaluation: robot i holds gait held_gaits[i % len] for its whole episode (None: random).
    held_gaits: tuple[int, ...] | None = None
    # Replay: every robot follows this command script (lta_policies.commands) instead of Table 4.
    script: tuple[Step, ...] | None = None
    # The scheduler's BGSParams.stance_feet: part of what π_L observes, so a policy is run with
    # the value it was trained with (its file's ``stance_feet``: ``ppo_config.load_actor``).
    stance_feet: str = DEFAULT_STANCE_FEET
    # Where s comes from: "estimator" (the SE on the noisy sensors) or "truth" (the simulator's
    # base state beside the same noisy joint sensors). None: the variant's training source, truth
    # for no_se alone. The paper trains π_L^noSE on truth and runs it on the SE ("error build-up in
    # the SE", Results), so evaluation asks for "estimator".
    state_source: str | None = None

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"unknown variant '{self.variant}'; valid: {', '.join(VARIANTS)}")
        if self.state_source not in (None, *STATE_SOURCES):
            raise ValueError(f"state_source must be one of {STATE_SOURCES} or None, got {self.state_source!r}")
        if self.num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {self.num_envs}")
        if self.rough_speed_limit is not None and not (self.rough_speed_limit > 0 and self.terrain == "curriculum"):
            raise ValueError(f"rough_speed_limit must be a speed > 0 on the curriculum terrain, got "
                             f"{self.rough_speed_limit} on {self.terrain!r}")


def yaw_of(quaternion: np.ndarray) -> np.ndarray:
    w, x, y, z = quaternion.T
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def foot_clearance(truth: GroundTruth) -> np.ndarray:
    """(N, 4) height of each foot's sole above the ground under it."""
    return truth.foot_position[..., 2] - truth.foot_ground_height - C.FOOT_RADIUS


def feet_in_yaw_frame(truth: GroundTruth) -> np.ndarray:
    """Feet as the BGS references them: x, y from the base in its yaw frame; z above the ground."""
    rel = truth.foot_position - truth.base_position[:, None, :]
    yaw = yaw_of(truth.base_quaternion)[:, None]
    c, s = np.cos(yaw), np.sin(yaw)
    x = c * rel[..., 0] + s * rel[..., 1]
    y = -s * rel[..., 0] + c * rel[..., 1]
    return np.stack([x, y, foot_clearance(truth)], axis=-1)


def truth_state_of(sensor: SensorData, truth: GroundTruth) -> EstimatedState:
    """s from simulator truth, for the ``no_se`` ablation (π_L without the estimator)."""
    return truth_state(sensor, truth.base_quaternion, truth.base_angular_velocity, truth.base_linear_velocity_body,
                       truth.base_height, truth.foot_contact)


@dataclass(frozen=True)
class StepRecord:
    """One control tick of N robots as the step left it, before any robot was reset: a robot that
    fell shows its fall, not its respawn. The env's reward is a function of it alone, and the
    evaluation protocols read nothing else. Arrays are the record's own (later steps do not
    change them); the first axis is N."""

    time: np.ndarray             # (N,) [s] since the robot's episode began
    action: np.ndarray           # (N, 12) π_L's output a this tick
    last_action: np.ndarray      # (N, 12) the tick before's (0 after a reset)
    sensor: SensorData           # sigma, noise-free
    truth: GroundTruth           # the simulator's state after the physics step
    state: EstimatedState        # s, what π_L observes (the estimator's, or truth for no_se)
    reference: GaitOutput        # the BGS output β_L of this tick
    v_cmd: np.ndarray            # (N, 3) [v_x, v_y, ω_z] as the scheduler took it: π_L observes it and is paid for it
    gait: np.ndarray             # (N,) commanded gait Γ
    jerk: np.ndarray             # (N, 12) q''' from the last three joint velocities [rad/s^3]
    fresh: np.ndarray            # (N,) True in an episode's first ticks: no jerk history yet
    fallen: np.ndarray           # (N,) the episode ended in a fall this tick
    time_outs: np.ndarray        # (N,) the episode ran out its time this tick without a fall


def locomotion_reward(step: StepRecord, cfg: LocomotionEnvConfig,
                      dt: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """r_L of one tick (Methods "Locomotion Policy") from its record and the config's weights;
    returns the reward and its terms, with the unweighted contact, velocity and y velocity errors."""
    w, truth, ref, sensor = cfg.weights, step.truth, step.reference, step.sensor
    feet_ref = np.stack([ref.p_x, ref.p_y, ref.p_z], axis=-1)
    v_planar = np.concatenate([truth.base_linear_velocity_body[:, :2], truth.base_angular_velocity[:, 2:3]], axis=1)
    terms = {
        "efficiency": rewards.efficiency(step.jerk, sensor.tau, step.action, step.last_action, w),
        "velocity": rewards.velocity_tracking(v_planar, step.v_cmd, w.velocity_scale, w.velocity_linear,
                                              w.velocity_linear_norm),
        "gait": rewards.gait_tracking(truth.foot_contact, ref.contact_ref, feet_in_yaw_frame(truth), feet_ref,
                                      w.swing_height_scale, w.swing_height_floor),
        "stability": rewards.stability(
            truth.foot_velocity, ref.contact_ref, truth.base_angular_velocity[:, :2],
            stability_error(truth.gravity_body), truth.base_height - cfg.target_height, sensor.q[:, HIP_JOINTS]),
    }
    terms["efficiency"] = np.where(step.fresh, 0.0, terms["efficiency"])
    weights = {"efficiency": w.efficiency, "velocity": w.velocity, "gait": w.gait, "stability": w.stability}
    reward = sum(weights[k] * v for k, v in terms.items()) * dt - w.fall_penalty * truth.fallen
    terms["contact_error"] = contact_error(truth.foot_contact, ref.contact_ref)
    terms["velocity_error"] = velocity_error(truth.base_linear_velocity_body, truth.base_angular_velocity[:, 2],
                                             step.v_cmd)
    # Logged apart: the y error (the slip while turning) is Figure 4's largest gap to the paper.
    terms["lateral_error"] = axis_errors(v_planar, step.v_cmd)[:, 1]
    return reward, terms


class LocomotionEnv:
    """rsl_rl VecEnv (v5) for π_L. Observation groups: "policy" (o_L) and "privileged"."""

    def __init__(self, cfg: LocomotionEnvConfig = LocomotionEnvConfig(), commands=None) -> None:
        """``commands``: a command source of lta_policies.commands (default: from ``cfg``)."""
        self.cfg = cfg
        self.num_envs = n = cfg.num_envs
        self.num_actions = C.NUM_JOINTS
        self.device = torch.device(cfg.device)
        self.rng = np.random.default_rng(cfg.seed)
        self.backend = MujocoBackend(num_envs=n, terrain=cfg.terrain, seed=cfg.seed, threads=cfg.threads)
        self.dt = self.backend.control_dt
        self.max_episode_length = int(round(cfg.episode_seconds / self.dt))
        self.estimator = StateEstimator(n, dt=self.dt)
        source = cfg.state_source or (TRUTH if cfg.variant == "no_se" else None)
        self.observes_truth = source == TRUTH
        self.scheduler = GaitScheduler(n, dt=self.dt, params=BGSParams(stance_feet=cfg.stance_feet))
        self.episode_length_buf = torch.zeros(n, dtype=torch.long)
        # Its own random stream: the other draws stay those of a run without it.
        self.curriculum = (TerrainCurriculum(n, np.random.default_rng([cfg.seed, 1]), flat_share=cfg.flat_share)
                           if cfg.terrain == "curriculum" else None)

        if commands is not None:
            self.commands = commands
        elif cfg.script is not None:
            self.commands = ScriptedCommands(n, list(cfg.script))
        else:
            self.commands = RandomCommands(n, self.dt, self.rng, cfg.commands, cfg.held_gaits)
        # The command curriculum of per-gait ranges (CommandConfig.initial_reach), when there is one.
        self._widen_commands = (self.commands.widen if isinstance(self.commands, RandomCommands)
                                and self.commands.cfg.has_curriculum else None)
        self.time = np.zeros(n)
        self.kp = np.full(n, C.KP)
        self.kd = np.full(n, C.KD)
        self.action = np.zeros((n, C.NUM_JOINTS))
        self.last_action = np.zeros((n, C.NUM_JOINTS))
        self.q_dot_history = np.zeros((2, n, C.NUM_JOINTS))
        self.episode_sums: dict[str, np.ndarray] = defaultdict(lambda: np.zeros(n))
        self.timing: dict[str, float] = defaultdict(float)
        self.last_step: StepRecord | None = None   # after the first step: that step's record
        self._reset(np.arange(n))
        self.state = self._estimate()
        self.reference = self._schedule()
        self.observations = self._observe()

    # --- VecEnv ---------------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        return self.observations

    def step(self, actions: torch.Tensor):
        t0 = time.perf_counter()
        self.last_action = self.action
        self.action = actions.detach().cpu().numpy().astype(float)
        q_target = joint_targets(self.action)
        t1 = time.perf_counter()
        self.sensor, self.truth = self.backend.step(q_target, kp=self.kp, kd=self.kd)
        t2 = time.perf_counter()
        self.time += self.dt
        self.episode_length_buf += 1
        self._update_commands()
        self.state = self._estimate()
        t3 = time.perf_counter()
        self.reference = self._schedule()
        t4 = time.perf_counter()
        record = self._record()
        reward, terms = locomotion_reward(record, self.cfg, self.dt)
        bad_terms = [name for name, value in terms.items() if not np.isfinite(value).all()]
        if bad_terms:
            raise FloatingPointError(f"non-finite reward term(s): {', '.join(bad_terms)}")
        for name, value in terms.items():
            self.episode_sums[name] += value
        fallen, timeouts = record.fallen, record.time_outs
        done = timeouts | fallen
        done_ids = np.flatnonzero(done)
        widen = self._widen_commands
        if len(done_ids) and (self.curriculum is not None or widen is not None):
            means = self._episode_means(done)
            # The command range is judged on flat ground: the rough bands' errors are the terrain
            # curriculum's to judge, and counted here they held the reach at its start (session 9).
            on_flat = (self.curriculum.levels[done_ids] == 0 if self.curriculum is not None
                       else np.ones(len(done_ids), dtype=bool))
            if self.curriculum is not None:
                self.curriculum.update(done_ids, fallen[done_ids], means["velocity_error"], means["contact_error"])
            if widen is not None:
                widen(means["velocity_error"][on_flat])
        log = self._episode_log(done, fallen)
        # Resets change the env's arrays in place; the record keeps the tick as it ended.
        self.last_step = copy.deepcopy(record) if len(done_ids) else record
        if len(done_ids):
            if widen is not None:
                log["/episode/command_reach"] = float(self.commands.reach)
            if self.curriculum is not None:
                log["/episode/terrain_level"] = float(self.curriculum.climbing_levels.mean())
            self._reset(done_ids)
            # The new episode's first observation: the estimator and the scheduler take the
            # spawn sample for the reset robots only.
            self.state = merge_rows(done, self._estimate(active=done), self.state)
            self.reference = merge_rows(done, self._schedule(active=done), self.reference)
        self.observations = self._observe()
        t5 = time.perf_counter()
        for key, dt in (("policy_io", t1 - t0), ("physics", t2 - t1), ("estimator", t3 - t2),
                        ("scheduler", t4 - t3), ("reward_obs", t5 - t4)):
            self.timing[key] += dt
        extras = {"time_outs": torch.as_tensor(timeouts, device=self.device), "log": log}
        return (self.observations, torch.as_tensor(reward, dtype=torch.float32, device=self.device),
                torch.as_tensor(done, device=self.device), extras)

    @property
    def command_reach(self) -> float | None:
        """How far the command curriculum has widened the per-gait ranges; None without one."""
        return float(self.commands.reach) if self._widen_commands is not None else None

    def curriculum_state(self) -> dict:
        """The terrain levels and command reach, saved with a checkpoint so that a resumed run
        goes on where it stood (empty without curricula)."""
        state = {}
        if self.curriculum is not None:
            state["terrain"] = self.curriculum.state_dict()
        if self._widen_commands is not None:
            state["commands"] = self.commands.state_dict()
        return state

    def load_curriculum_state(self, state: dict) -> list[str]:
        """Takes what ``curriculum_state`` saved; returns the names of the curricula it restored."""
        restored = []
        if self.curriculum is not None and "terrain" in state:
            self.curriculum.load_state_dict(state["terrain"])
            restored.append(f"terrain (mean level {self.curriculum.climbing_levels.mean():.2f})")
        if self._widen_commands is not None and "commands" in state:
            self.commands.load_state_dict(state["commands"])
            restored.append(f"commands (reach {self.commands.reach:.2f})")
        return restored

    def close(self) -> None:
        """Frees the simulator's worker threads and models."""
        self.backend.close()

    # --- internals ------------------------------------------------------------------------------
    def _reset(self, ids: np.ndarray) -> None:
        k, rc = len(ids), self.cfg.randomization
        q0 = C.NOMINAL_Q + self.rng.uniform(-rc.init_q_range, rc.init_q_range, (k, C.NUM_JOINTS))
        friction = np.clip(rc.friction_mean + rc.friction_std * self.rng.standard_normal(k), *rc.friction_range)
        mass = np.clip(rc.trunk_mass_std * self.rng.standard_normal(k), *rc.trunk_mass_range)
        self.backend.set_dynamics(ids, foot_friction=friction, trunk_mass_offset=mass)
        self.kp[ids] = C.KP * np.clip(1 + rc.gain_std * self.rng.standard_normal(k), *rc.gain_range)
        self.kd[ids] = C.KD * np.clip(1 + rc.gain_std * self.rng.standard_normal(k), *rc.gain_range)
        if self.curriculum is None:
            self.sensor, self.truth = self.backend.reset(env_ids=ids, q=q0)
        else:
            xy, yaw = self.curriculum.spawn(ids)
            self.sensor, self.truth = self.backend.reset(env_ids=ids, q=q0, base_xy=xy, base_yaw=yaw)
        self.estimator.reset(ids)
        self.scheduler.reset(ids)
        self.time[ids] = 0.0
        self.episode_length_buf[ids] = 0
        self.commands.reset(ids)
        self._update_commands()
        self.action[ids] = self.last_action[ids] = 0.0
        self.q_dot_history[:, ids] = 0.0

    def _update_commands(self) -> None:
        self.v_cmd, self.gait = self.commands.update(self.time)
        limit = self.cfg.rough_speed_limit
        if limit is not None:
            rough = SPEED_LIMITED_LEVELS[self.curriculum.levels]
            self.v_cmd = self.v_cmd.copy()   # the command source's own state stays as it was
            self.v_cmd[rough, 0] = np.clip(self.v_cmd[rough, 0], -limit, limit)

    def _estimate(self, active: np.ndarray | None = None) -> EstimatedState:
        # Every variant senses its joints through Table 4's noise; only the base state differs.
        noisy = add_sensor_noise(self.sensor, self.rng, scale=self.cfg.randomization.sensor_noise_scale)
        if self.observes_truth:
            return truth_state_of(noisy, self.truth)
        state, _ = self.estimator.update(noisy, active=active)
        return state

    def _schedule(self, active: np.ndarray | None = None):
        s = self.state
        out = self.scheduler.step(self.v_cmd, self.gait, s.v_body, s.omega_body, s.base_height, active=active)
        # The scheduler would keep the last command in place of a non-finite one, as it must in the
        # stack; in training that is a broken command source, which must not pass unseen.
        bad = np.flatnonzero(out.diagnostics.command_rejected)
        if len(bad):
            raise FloatingPointError(f"non-finite velocity command v_cmd from the command source (robots "
                                     f"{', '.join(map(str, bad[:8]))})")
        return out

    def _observe(self) -> TensorDict:
        # The command as the scheduler took it (validated, within BGSParams.max_command), which the
        # π_L node reads from GaitReference: training and the stack see the same number.
        policy_obs = locomotion_observation(self.reference.beta_L, self.state.vector(), self.reference.v_cmd,
                                            self.cfg.variant)
        bad_terms = non_finite_terms(policy_obs, self.cfg.variant)
        if bad_terms:
            raise FloatingPointError(f"non-finite observation term(s): {'; '.join(bad_terms)}")
        truth = self.truth
        terms = {"base_linear_velocity_body": truth.base_linear_velocity_body,
                 "base_angular_velocity": truth.base_angular_velocity, "gravity_body": truth.gravity_body,
                 "base_height": truth.base_height[:, None], "foot_contact": truth.foot_contact.astype(float),
                 "foot_clearance": foot_clearance(truth), "phase": self.reference.phase,
                 "kp_scale": (self.kp / C.KP)[:, None]}
        privileged = np.concatenate([terms[name] for name, _ in PRIVILEGED_LAYOUT], axis=1)
        as_tensor = lambda a: torch.as_tensor(a, dtype=torch.float32, device=self.device)  # noqa: E731
        return TensorDict({"policy": as_tensor(policy_obs),
                           "privileged": as_tensor(privileged)}, batch_size=[self.num_envs])

    def _record(self) -> StepRecord:
        """This tick's record; advances the joint-velocity history that the jerk needs."""
        q_dot = self.sensor.q_dot
        jerk = (q_dot - 2 * self.q_dot_history[1] + self.q_dot_history[0]) / self.dt ** 2
        self.q_dot_history = np.stack([self.q_dot_history[1], q_dot])
        length = self.episode_length_buf.numpy()
        fallen = self.truth.fallen
        return StepRecord(
            time=self.time.copy(), action=self.action.copy(), last_action=self.last_action.copy(),
            sensor=self.sensor, truth=self.truth, state=self.state, reference=self.reference,
            v_cmd=self.reference.v_cmd.copy(), gait=np.array(self.gait), jerk=jerk,
            fresh=length <= 2,   # the first ticks after a reset have no jerk history
            fallen=fallen, time_outs=(length >= self.max_episode_length) & ~fallen)

    def _episode_means(self, done: np.ndarray) -> dict[str, np.ndarray]:
        """Each finished robot's per-tick mean of every episode sum."""
        length = np.maximum(self.episode_length_buf.numpy()[done], 1)
        return {k: v[done] / length for k, v in self.episode_sums.items()}

    def _episode_log(self, done: np.ndarray, fallen: np.ndarray) -> dict[str, float]:
        if not done.any():
            return {}
        log = {f"/episode/{k}": float(v.mean()) for k, v in self._episode_means(done).items()}
        log["/episode/fall_rate"] = float(fallen[done].mean())
        for v in self.episode_sums.values():
            v[done] = 0.0
        return log
