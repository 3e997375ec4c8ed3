"""Train π_G, the gait-selection policy, with rsl_rl's PPO (``python -m lta_policies.train gait``).

    python -m lta_policies.train gait --variant {uni,cot,tau,wext,cerr} [--terrain mixed|curriculum|flat|h1|h2|h3]
        [--policy-ratio K] [--locomotion-policy PI_L.pt] [--max-speed V] [--straight-share S] [--slow-share S]
        [--envs N] [--steps N] [--threads N] [--device cpu|cuda] [--iterations K] [--resume RUN_DIR] [--seed S]

The env is lta_policies.gait_env.GaitEnv: the shipped π_L (or --locomotion-policy) frozen inside,
running every control tick; π_G chooses one of the eight gaits every --policy-ratio ticks (default
5: at 20 Hz, the paper's ratio of π_L's 500 Hz to π_G's 100 Hz at our 100 Hz π_L). The reward r_G
and its variants: lta_policies.gait_rewards. The action is categorical
(lta_policies.gait_distribution).

Runs go to runs/gait_<variant>_<date>_<time>/ as π_L's do: TensorBoard logs, model_<it>.pt
checkpoints, config.json, provenance.json (command, commit, seed, the frozen π_L and its sha256,
samples, time) and at the end actor.pt, the deployment weights (o_G -> 8 logits; the gait is their
argmax; lta_policies.gait_observation.load_gait_policy loads it). rsl_rl prints each iteration's
progress with an ETA. Ctrl-C or SIGTERM saves and exports; --resume continues a run from its
newest checkpoint with the run's own env settings. Ship with ``python -m lta_policies.ship RUN_DIR
--name pi_G_uni``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

import torch

from lta_policies import SHIPPED_LOCOMOTION_POLICY
from lta_policies.gait_distribution import CLASS_NAME
from lta_policies.gait_env import MIXED_TERRAIN, GaitCommandConfig, GaitEnv, GaitEnvConfig
from lta_policies.gait_rewards import VARIANTS, GaitRewardConfig
from lta_policies.policy_file import file_sha256
from lta_policies.ppo_config import export_actor, ppo_runner_config
from lta_policies.train import (git_commit, latest_checkpoint, learn_until_stopped, session_totals,
                                stop_on_non_finite_loss, stop_on_sigterm, write_session)
from lta_sim.terrain import TERRAINS

GAIT_TERRAINS = (MIXED_TERRAIN, *TERRAINS)
ENTROPY_COEF = 0.01   # ours: the usual value for a discrete PPO head (π_L's Gaussian uses 0.005)
# The env settings a run keeps for its whole life: (CLI option, default). Ours: top speed 2.5 m/s,
# not Supplementary Table 4's 1.5, as Figure 4's profile and Figure 5's sweep go there (and the
# shipped π_L runs at it); π_G every 5 control ticks, the paper's ratio of rates (π_L 500 Hz,
# π_G 100 Hz) at our 100 Hz π_L: choosing every tick, 100 Hz, a π_G flipped between gaits at a
# steady command (session 13; docs/design.md, "π_G").
RUN_SETTINGS = {"variant": "uni", "terrain": MIXED_TERRAIN, "policy_ratio": 5,
                "locomotion_policy": str(SHIPPED_LOCOMOTION_POLICY), "max_speed": 2.5, "straight_share": 0.25,
                "slow_share": 0.2, "contact_error_scale": GaitRewardConfig.contact_error_scale}
# What a run recorded before a setting existed trained with.
SETTINGS_BEFORE = {"straight_share": 0.0, "slow_share": 0.0, "contact_error_scale": 1.0}


def recorded_settings(saved: dict) -> dict:
    """A run's settings from its config.json, those it predates filled in as they were then."""
    return {**SETTINGS_BEFORE, **saved}


def gait_commands(settings: dict) -> GaitCommandConfig:
    """π_G's command sampler for a run's settings (training and ship's check alike)."""
    return GaitCommandConfig(vx_range=(0.0, settings["max_speed"]), straight_share=settings["straight_share"],
                             slow_share=settings["slow_share"])


def gait_reward_config(settings: dict) -> GaitRewardConfig:
    """r_G for a run's settings (training and ship's check alike)."""
    return GaitRewardConfig(variant=settings["variant"], contact_error_scale=settings["contact_error_scale"])


def make_gait_runner(env: GaitEnv, *, steps: int, log_dir: str | None, device: str, save_interval: int = 50,
                     learning_rate: float = 5e-4, experiment_name: str = "lta_gait_uni"):
    """rsl_rl's OnPolicyRunner for π_G: LTA's PPO settings (ppo_config, Table 3) with the
    categorical distribution over the eight gaits."""
    from rsl_rl.runners import OnPolicyRunner

    cfg = ppo_runner_config(num_steps_per_env=steps, save_interval=save_interval, experiment_name=experiment_name,
                            learning_rate=learning_rate, entropy_coef=ENTROPY_COEF)
    cfg["actor"]["distribution_cfg"] = {"class_name": CLASS_NAME}
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, device=device)
    for group in runner.alg.optimizer.param_groups:
        group["foreach"] = True
    runner.alg.update = stop_on_non_finite_loss(runner.alg.update)
    return runner


def export_gait_actor(runner, path: Path) -> None:
    """The deployment weights: the actor MLP (o_G -> logits) and its normaliser, π_L's format."""
    export_actor(runner.alg.save(), path, activation="leaky_relu", obs_groups=["policy"])


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.train gait", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--variant", choices=VARIANTS,
                        help="uni: r_u and all four metrics (the paper's π_G^uni); cot, tau, wext, cerr: r_u and "
                             "that one metric (default: uni, or the resumed run's)")
    parser.add_argument("--terrain", choices=GAIT_TERRAINS,
                        help="mixed: each episode on a band drawn from flat to h3 roughness (ours); curriculum: "
                             "π_L's adaptive bands; or one terrain for all robots (default: mixed)")
    parser.add_argument("--policy-ratio", type=int, help="control (π_L) ticks per π_G step (default: 5: π_G at 20 Hz)")
    parser.add_argument("--locomotion-policy", type=Path,
                        help=f"the frozen π_L's deployment weights (default: {SHIPPED_LOCOMOTION_POLICY.name})")
    parser.add_argument("--max-speed", type=float,
                        help="top commanded v_x [m/s] (default: 2.5, Figure 4's top; Supplementary Table 4 has 1.5)")
    parser.add_argument("--straight-share", type=float,
                        help="share of moving commands with ω_z = 0, as Figure 5's sweep (default: 0.25)")
    parser.add_argument("--slow-share", type=float,
                        help="share of commands with v_x ~ U(0, 0.5) m/s, where stand and a moving gait meet "
                             "(default: 0.2)")
    parser.add_argument("--contact-error-scale", type=float, metavar="S",
                        help="r_G reads the contact error as ψ(c_err / S); c_err lies in 0-0.25, where ψ at S = 1 "
                             "moves by under 0.06 (default: "
                             f"{GaitRewardConfig.contact_error_scale:g}, or the resumed run's)")
    parser.add_argument("--envs", type=int, default=256, help="parallel robots (default: 256)")
    parser.add_argument("--steps", type=int, default=24, help="π_G steps per env per iteration (default: 24)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="threads for MuJoCo and for torch on the CPU (default: all cores)")
    parser.add_argument("--device", default="cpu", help="torch device for π_G's networks (default: cpu)")
    parser.add_argument("--iterations", type=int, default=1500, help="PPO iterations to run (default: 1500)")
    parser.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations (default: 50)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and torch (default: 0)")
    parser.add_argument("--learning-rate", type=float, default=5e-4, help="Adam's learning rate (default: 5e-4, Table 3)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run from its newest checkpoint")
    parser.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where new runs go (default: runs/)")
    return parser


def run_settings(args: argparse.Namespace, parser: argparse.ArgumentParser) -> dict:
    """The env settings of this session: the resumed run's own (asking for others is an error),
    else those asked for, else the defaults."""
    asked = {key: getattr(args, key) for key in RUN_SETTINGS}
    if asked["locomotion_policy"] is not None:
        asked["locomotion_policy"] = str(asked["locomotion_policy"])
    if not args.resume:
        return {key: default if asked[key] is None else asked[key] for key, default in RUN_SETTINGS.items()}
    config = args.resume / "config.json"
    if not config.is_file():
        parser.error(f"--resume {args.resume}: no config.json, not a training run")
    saved = json.loads(config.read_text()).get("settings")
    if saved is None:
        parser.error(f"--resume {args.resume}: not a π_G run")
    saved = recorded_settings(saved)
    for key, value in asked.items():
        if value is not None and value != saved[key]:
            parser.error(f"--resume {args.resume}: that run trains with {key} = {saved[key]!r}, not {value!r}")
    return saved


def main(argv: list[str] | None = None) -> int:
    """``argv``: the options after ``gait`` (default: the command line's)."""
    argv = sys.argv[2:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.envs < 1 or args.steps < 1 or args.iterations < 1 or args.threads < 1 or args.save_interval < 1:
        parser.error("--envs, --steps, --iterations, --threads and --save-interval must be >= 1")
    if args.policy_ratio is not None and args.policy_ratio < 1:
        parser.error(f"--policy-ratio must be >= 1, got {args.policy_ratio}")
    if args.max_speed is not None and not args.max_speed > 0:
        parser.error(f"--max-speed must be > 0, got {args.max_speed:g}")
    for option in ("straight_share", "slow_share"):
        value = getattr(args, option)
        if value is not None and not 0.0 <= value <= 1.0:
            parser.error(f"--{option.replace('_', '-')} must lie in [0, 1], got {value:g}")
    if args.contact_error_scale is not None and not (math.isfinite(args.contact_error_scale)
                                                     and args.contact_error_scale > 0):
        parser.error(f"--contact-error-scale must be a finite number > 0, got {args.contact_error_scale:g}")
    if not args.learning_rate > 0:
        parser.error(f"--learning-rate must be > 0, got {args.learning_rate:g}")
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error("--device cuda asked for, but torch sees no CUDA device")
    settings = run_settings(args, parser)
    locomotion_policy = Path(settings["locomotion_policy"])
    if not locomotion_policy.is_file():
        parser.error(f"--locomotion-policy: no such file {locomotion_policy}")
    checkpoint = None
    if args.resume:
        checkpoint = latest_checkpoint(args.resume)
        if checkpoint is None:
            parser.error(f"no model_<it>.pt checkpoint in {args.resume}")
        run_dir = args.resume
    else:
        run_dir = args.runs_dir / time.strftime(f"gait_{settings['variant']}_%Y%m%d_%H%M%S")
    run_dir.mkdir(parents=True, exist_ok=True)

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    env_cfg = GaitEnvConfig(
        num_envs=args.envs, threads=args.threads, seed=args.seed, device=args.device,
        terrain=settings["terrain"], policy_ratio=settings["policy_ratio"],
        locomotion_policy=str(locomotion_policy),
        commands=gait_commands(settings),
        rewards=gait_reward_config(settings))
    try:
        env = GaitEnv(env_cfg)
    except ValueError as error:   # a π_L file that cannot serve, in one line
        parser.error(str(error))
    runner = make_gait_runner(env, steps=args.steps, log_dir=str(run_dir), device=args.device,
                              save_interval=args.save_interval, learning_rate=args.learning_rate,
                              experiment_name=f"lta_gait_{settings['variant']}")
    start_iteration = 0
    if checkpoint is not None:
        print(f"[train] resuming {run_dir} from {checkpoint}", flush=True)
        runner.load(str(checkpoint), map_location=args.device)
        for group in runner.alg.optimizer.param_groups:
            group["lr"] = args.learning_rate
        runner.alg.learning_rate = args.learning_rate
        start_iteration = runner.current_learning_iteration
    samples_per_iteration = args.envs * args.steps
    (run_dir / "config.json").write_text(json.dumps({"policy": "gait", "settings": settings, "env": asdict(env_cfg),
                                                     "runner": runner.cfg}, indent=2, default=str))
    print(f"[train] gait/{settings['variant']}: {args.envs} envs x {args.steps} steps = {samples_per_iteration} "
          f"samples per iteration, {args.iterations} iterations on {args.device} with {args.threads} threads, "
          f"terrain {settings['terrain']}, π_L {locomotion_policy.name} frozen, π_G every "
          f"{settings['policy_ratio']} control tick(s) -> {run_dir}; a checkpoint every {args.save_interval} "
          f"(--resume {run_dir} continues from the newest)", flush=True)
    stop_on_sigterm()
    started = time.time()
    session = {
        "command": " ".join([Path(sys.executable).name, "-m", "lta_policies.train", "gait", *argv]),
        "commit": git_commit(), "seed": args.seed, "start_iteration": start_iteration, "init_from": None,
        "recipe": None, **settings,
        "locomotion_policy_sha256": file_sha256(locomotion_policy),
        "device": args.device, "threads": args.threads, "world_size": 1, "learning_rate": args.learning_rate,
        "started_at": round(started, 1), "end_iteration": None,
    }
    provenance_path = run_dir / "provenance.json"
    write_session(provenance_path, session, new=True)
    if not learn_until_stopped(runner, run_dir, args.iterations, bool(args.resume)):
        return 1
    wall = time.time() - started
    runner.save(str(run_dir / f"model_{runner.current_learning_iteration}.pt"))
    export_gait_actor(runner, run_dir / "actor.pt")
    timing = {**env.timing, **{f"locomotion.{k}": v for k, v in env.loco.timing.items()}}
    total = env.timing["pi_L"] + env.timing["locomotion_env"] + env.timing["gait_reward_obs"]
    session.update({
        **session_totals(runner, start_iteration, samples_per_iteration, wall),
        "env_physics_share": round(timing["locomotion.physics"] / max(total, 1e-9), 3),
        "env_pi_L_share": round(timing["pi_L"] / max(total, 1e-9), 3),
    })
    write_session(provenance_path, session, new=False)
    print(f"[train] done in {wall / 60:.1f} min; deployment weights: {run_dir / 'actor.pt'}", flush=True)
    return 0
