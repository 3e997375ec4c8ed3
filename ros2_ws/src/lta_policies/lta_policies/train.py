"""Train LTA's policies with rsl_rl's PPO.

    python -m lta_policies.train locomotion --variant {bio,no_beta,no_se} [--envs N]
        [--threads N] [--device cpu|cuda] [--iterations K] [--resume RUN_DIR | --init-from CKPT] [--seed S]

Runs write to runs/<policy>_<variant>_<date>_<time>/: TensorBoard logs, checkpoints
(model_<it>.pt, actor, critic, optimiser and observation normalisers) every --save-interval
iterations, and at the end the deployment weights actor.pt (actor + normaliser, loadable with
lta_policies.ppo_config.load_actor) with provenance.json (command, seed, commit, samples, time).
rsl_rl prints per-iteration progress (steps/s, reward terms, ETA). --resume continues a run in
its own directory from its newest checkpoint; --init-from starts a new run from a checkpoint's
networks, normaliser and optimiser (fine-tuning after a change of reward or commands).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import torch

from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.observation import VARIANTS
from lta_policies.ppo_config import export_actor, install_std_floor, ppo_runner_config

INIT_STD = 0.5  # ours: q* = 0.8 a + q0, so std 1 would be 0.8 rad of joint noise


def checkpoint_iterations(run_dir: Path) -> list[int]:
    """The iterations of the run's model_<it>.pt checkpoints, in order."""
    return sorted(int(m.group(1)) for p in run_dir.glob("model_*.pt") if (m := re.fullmatch(r"model_(\d+)\.pt", p.name)))


def latest_checkpoint(run_dir: Path) -> Path | None:
    iterations = checkpoint_iterations(run_dir)
    return run_dir / f"model_{iterations[-1]}.pt" if iterations else None


def git_commit() -> str:
    try:
        root = Path(__file__).resolve().parents[3]
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + ("-dirty" if dirty else "") if out.returncode == 0 else "unknown"
    except OSError:
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.train", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", choices=["locomotion"], help="which policy: locomotion = π_L")
    parser.add_argument("--variant", choices=VARIANTS, default="bio",
                        help="bio: the paper's π_L; no_beta: without β_L in the observation; "
                             "no_se: simulator truth instead of the estimator (default: bio)")
    parser.add_argument("--envs", type=int, default=256, help="parallel robots (default: 256)")
    parser.add_argument("--steps", type=int, default=24, help="control steps per env per iteration (default: 24)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="MuJoCo threads (default: all cores)")
    parser.add_argument("--device", default="cpu", help="torch device for the networks: cpu or cuda (default: cpu)")
    parser.add_argument("--iterations", type=int, default=1500, help="PPO iterations to run (default: 1500)")
    parser.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations (default: 50)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and torch (default: 0)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run from its newest checkpoint")
    parser.add_argument("--learning-rate", type=float, default=5e-4,
                        help="Adam's learning rate, also over a loaded checkpoint's (default: 5e-4, Table 3; "
                             "lower it to settle a fine-tuning)")
    parser.add_argument("--init-from", type=Path, metavar="CKPT",
                        help="start a new run from this model_<it>.pt (fine-tune); its iteration count carries on")
    parser.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where new runs go (default: runs/)")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.envs < 1 or args.steps < 1 or args.iterations < 1 or args.threads < 1:
        parser.error("--envs, --steps, --iterations and --threads must be >= 1")
    if not args.learning_rate > 0:
        parser.error(f"--learning-rate must be > 0, got {args.learning_rate:g}")
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error("--device cuda asked for, but torch sees no CUDA device")
    if args.resume and args.init_from:
        parser.error("--resume and --init-from exclude each other")
    if args.init_from and not args.init_from.is_file():
        parser.error(f"--init-from: no such checkpoint {args.init_from}")
    checkpoint = args.init_from
    if args.resume:
        checkpoint = latest_checkpoint(args.resume)
        if checkpoint is None:
            parser.error(f"no model_<it>.pt checkpoint in {args.resume}")
        run_dir = args.resume
    else:
        run_dir = args.runs_dir / time.strftime(f"{args.policy}_{args.variant}_%Y%m%d_%H%M%S")
    run_dir.mkdir(parents=True, exist_ok=True)

    torch.manual_seed(args.seed)
    env_cfg = LocomotionEnvConfig(num_envs=args.envs, variant=args.variant, threads=args.threads,
                                  seed=args.seed, device=args.device)
    env = LocomotionEnv(env_cfg)
    cfg = ppo_runner_config(num_steps_per_env=args.steps, save_interval=args.save_interval,
                            experiment_name=f"lta_{args.policy}_{args.variant}", init_std=INIT_STD,
                            learning_rate=args.learning_rate)
    from rsl_rl.runners import OnPolicyRunner

    runner = OnPolicyRunner(env, cfg, log_dir=str(run_dir), device=args.device)
    install_std_floor(runner)
    start_iteration = 0
    if checkpoint is not None:
        print(f"[train] {'resuming' if args.resume else 'starting'} {run_dir} from {checkpoint}", flush=True)
        runner.load(str(checkpoint))
        start_iteration = runner.current_learning_iteration
        # The loaded optimiser state carries its own learning rate; the fixed schedule never resets it.
        for group in runner.alg.optimizer.param_groups:
            group["lr"] = args.learning_rate
        runner.alg.learning_rate = args.learning_rate
    (run_dir / "config.json").write_text(json.dumps({"env": asdict(env_cfg), "runner": cfg}, indent=2, default=str))

    print(f"[train] {args.policy}/{args.variant}: {args.envs} envs x {args.steps} steps = "
          f"{args.envs * args.steps} samples per iteration, {args.iterations} iterations -> {run_dir}", flush=True)
    started = time.time()
    try:
        runner.learn(num_learning_iterations=args.iterations, init_at_random_ep_len=not args.resume)
    except KeyboardInterrupt:
        print(f"[train] interrupted at iteration {runner.current_learning_iteration}; saving", flush=True)
    wall = time.time() - started
    iterations_done = runner.current_learning_iteration - start_iteration + 1  # both ends count
    final = run_dir / f"model_{runner.current_learning_iteration}.pt"
    runner.save(str(final))
    export_actor(runner, run_dir / "actor.pt")

    physics_share = env.timing["physics"] / max(sum(env.timing.values()), 1e-9)
    provenance_path = run_dir / "provenance.json"
    previous = json.loads(provenance_path.read_text()) if provenance_path.exists() else {"sessions": []}
    previous["sessions"].append({
        "command": " ".join([Path(sys.executable).name, "-m", "lta_policies.train", *(argv or sys.argv[1:])]),
        "commit": git_commit(), "seed": args.seed, "start_iteration": start_iteration,
        "init_from": str(args.init_from) if args.init_from else None,
        "end_iteration": runner.current_learning_iteration,
        "samples": args.envs * args.steps * iterations_done, "wall_time_s": round(wall, 1),
        "env_physics_share": round(physics_share, 3), "device": args.device, "threads": args.threads,
        "learning_rate": args.learning_rate,
    })
    provenance_path.write_text(json.dumps(previous, indent=2))
    print(f"[train] done in {wall / 60:.1f} min; deployment weights: {run_dir / 'actor.pt'}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
