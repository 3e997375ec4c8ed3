"""Train LTA's policies with rsl_rl's PPO.

    python -m lta_policies.train locomotion --variant {bio,no_beta,no_se} [--recipe flat|rough|robust]
        [--envs N] [--threads N] [--device cpu|cuda] [--precision fp32|bf16] [--iterations K]
        [--resume RUN_DIR | --init-from CKPT_OR_WEIGHTS [--critic-warmup K]] [--seed S]

    python -m lta_policies.train gait --variant {uni,cot,tau,wext,cerr} ...   (π_G: see
        ``python -m lta_policies.train gait --help`` and lta_policies.train_gait)

Recipes: "flat" is the paper's: flat ground, Supplementary Table 4's commands (v_x 0-1.5 m/s,
no v_y). "rough" (ours) keeps those commands on a terrain curriculum (lta_policies.curriculum);
"robust" (ours) adds per-gait command ranges up to 2.5 m/s with v_y (commands.WIDE_COMMANDS).

Runs write to runs/<policy>_<variant>_<date>_<time>/: TensorBoard logs, checkpoints
(model_<it>.pt, actor, critic, optimiser and observation normalisers) every --save-interval
iterations, and at the end the deployment weights actor.pt (actor + normaliser, loadable with
lta_policies.ppo_config.load_actor) with provenance.json (command, seed, commit, samples, time).
rsl_rl prints per-iteration progress (samples/s, collection and update time, reward terms, ETA).
Ctrl-C or SIGTERM stops a run cleanly: it saves a checkpoint and exports actor.pt. --resume
continues a run in its own directory from its newest checkpoint and its curricula' state (after a crash, at most one save
interval is lost); --init-from starts a new run from a checkpoint's networks, normaliser,
optimiser and curricula (fine-tuning after a change of reward or commands, or going back to an
earlier checkpoint of a run), or from deployment weights (a
shipped policy such as lta_policies/data/pi_L_bio.pt: actor, normaliser and std; the critic
starts fresh and learns alone for --critic-warmup iterations first). Deployment weights keep no
curriculum state, so a fine-tuning from them widens the "robust" command ranges again from 0.6 unless
--command-reach 1 starts them whole.

Under torchrun (WORLD_SIZE > 1, --device cuda) each process drives one GPU through rsl_rl's
torch.distributed support: rank r simulates its own robots with seed --seed + r, and only rank 0
logs, checkpoints and writes the run's files.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import torch

from lta_bgs.gaits import NUM_GAITS, parse_gait
from lta_bgs.scheduler import DEFAULT_STANCE_FEET, STANCE_FEET
from lta_policies.commands import CommandConfig
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.observation import VARIANTS
from lta_policies.ppo_config import (ENTROPY_COEF, LEARNING_RATE, MIN_STD, export_actor, install_std_floor,
                                     ppo_runner_config)
from lta_policies.recipes import DEFAULT_RECIPE, RECIPES
from lta_policies.rewards import RewardWeights
from lta_policies.warm_start import freeze_actor, is_deployment_file, load_deployed_actor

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


PRECISIONS = ("fp32", "bf16")
DEFAULT_CRITIC_WARMUP = 50   # iterations; a fresh critic's values are noise before that


def make_runner(env, *, steps: int, log_dir: str | None, device: str, save_interval: int = 50,
                learning_rate: float = LEARNING_RATE, experiment_name: str = "lta_locomotion_bio",
                precision: str = "fp32", symmetry: bool = False, entropy_coef: float = ENTROPY_COEF,
                min_std: float = MIN_STD):
    """rsl_rl's OnPolicyRunner for ``env`` with LTA's PPO settings (ppo_config), its std floor, and
    Adam's foreach implementation (the same arithmetic, bit for bit, in fewer kernel calls).

    precision "bf16": rsl_rl's mixed precision for the PPO update (its forward passes and losses
    under bfloat16 autocast; weights, optimiser and the rollout stay float32). On a CPU with AMX
    (Intel Sapphire Rapids and later) the update's matrix products run several times faster.

    symmetry: every mini-batch is followed by its left-right mirror image (lta_policies.symmetry,
    rsl_rl's data augmentation), so the policy learns both sides from each side's samples."""
    from rsl_rl.runners import OnPolicyRunner

    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    cfg = ppo_runner_config(num_steps_per_env=steps, save_interval=save_interval, experiment_name=experiment_name,
                            init_std=INIT_STD, learning_rate=learning_rate,
                            entropy_coef=entropy_coef, min_std=min_std)
    cfg["algorithm"]["use_mixed_precision"] = precision == "bf16"
    if symmetry:
        from lta_policies.symmetry import augment_with_mirror

        cfg["algorithm"]["symmetry_cfg"] = {"use_data_augmentation": True, "use_mirror_loss": False,
                                            "mirror_loss_coeff": 0.0, "data_augmentation_func": augment_with_mirror}
    runner = OnPolicyRunner(env, cfg, log_dir=log_dir, device=device)
    install_std_floor(runner)
    for group in runner.alg.optimizer.param_groups:
        group["foreach"] = True
    runner.alg.update = stop_on_non_finite_loss(runner.alg.update)
    return runner


def stop_on_non_finite_loss(update):
    """Wrap PPO's update so that a NaN or inf loss stops training, naming the loss."""
    def checked_update(*args, **kwargs):
        losses = update(*args, **kwargs)
        bad = [name for name, value in losses.items() if not math.isfinite(float(value))]
        if bad:
            raise FloatingPointError(f"non-finite PPO loss(es): {', '.join(bad)}")
        return losses
    return checked_update


def save_with_curricula(runner, env) -> None:
    """Every checkpoint carries the env's curriculum state in rsl_rl's ``infos``, so a resumed run
    keeps its terrain levels and command reach instead of starting them over."""
    save = runner.save

    def saving(path: str, infos: dict | None = None) -> None:
        save(path, {**(infos or {}), "curricula": env.curriculum_state()})
    runner.save = saving


def restore_curricula(env, infos: dict | None, checkpoint: Path) -> None:
    state = (infos or {}).get("curricula")
    if state is None:
        if env.curriculum_state():
            print(f"[train] warning: {checkpoint.name} holds no curriculum state (saved before it was kept); "
                  "the curricula start over", flush=True)
        return
    restored = env.load_curriculum_state(state)
    if restored:
        print(f"[train] curricula restored: {', '.join(restored)}", flush=True)


def check_command_reach(reach: float | None, commands: CommandConfig, resume: bool,
                        parser: argparse.ArgumentParser) -> None:
    """--command-reach starts a new run's command curriculum: a usage error where the recipe has no
    such curriculum, on --resume (the run goes on at its checkpoint's reach) or outside (0, 1]."""
    if reach is None:
        return
    if resume:
        parser.error("--command-reach starts a new run's command curriculum; a resumed run goes on at "
                     "its checkpoint's reach")
    if not commands.has_curriculum:
        parser.error("--command-reach needs a recipe with a command curriculum (robust)")
    if not (math.isfinite(reach) and 0.0 < reach <= 1.0):
        parser.error(f"--command-reach must lie in (0, 1], got {reach:g}")


def bf16_is_fast(device: str) -> bool:
    """Whether bfloat16 matrix products have hardware support on ``device``."""
    if device.startswith("cuda"):
        return torch.cuda.is_bf16_supported()
    return bool(torch.backends.mkldnn.is_available() and torch.ops.mkldnn._is_mkldnn_bf16_supported())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.train", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy", choices=["locomotion", "gait"],
                        help="which policy: locomotion = π_L; gait = π_G (its own options: train gait --help)")
    parser.add_argument("--variant", choices=VARIANTS, default="bio",
                        help="bio: the paper's π_L; no_beta: without β_L in the observation; "
                             "no_se: simulator truth instead of the estimator (default: bio)")
    parser.add_argument("--recipe", choices=sorted(RECIPES),
                        help="flat: the paper's (flat ground, Table 4 commands); rough: Table 4 commands on a terrain "
                             "curriculum; robust: the curriculum and commands up to 2.5 m/s with v_y "
                             "(default: flat, or the resumed run's)")
    parser.add_argument("--envs", type=int, default=256, help="parallel robots (default: 256)")
    parser.add_argument("--steps", type=int, default=24, help="control steps per env per iteration (default: 24)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="threads for MuJoCo and for torch on the CPU (default: all cores)")
    parser.add_argument("--device", default="cpu", help="torch device for the networks: cpu or cuda (default: cpu)")
    parser.add_argument("--iterations", type=int, default=1500, help="PPO iterations to run (default: 1500)")
    parser.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations (default: 50)")
    parser.add_argument("--seed", type=int,
                        help="seed of the env and torch (default: 0, or with --resume the run's own seed)")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue this run from its newest checkpoint")
    parser.add_argument("--learning-rate", type=float, default=LEARNING_RATE,
                        help=f"Adam's learning rate, also over a loaded checkpoint's (default: {LEARNING_RATE:g}, Table 3; "
                             "lower it to settle a fine-tuning)")
    parser.add_argument("--init-from", type=Path, metavar="CKPT_OR_WEIGHTS",
                        help="start a new run from this model_<it>.pt (fine-tune; its iteration count carries "
                             "on) or from deployment weights such as a shipped policy (a fresh critic)")
    parser.add_argument("--entropy-coef", type=float, default=ENTROPY_COEF,
                        help="PPO's entropy bonus; lower it when the action std drifts up over a long "
                             f"fine-tuning (default: {ENTROPY_COEF})")
    parser.add_argument("--min-std", type=float, default=MIN_STD,
                        help=f"the floor of the action std (default: {MIN_STD:g}, Table 3). The deployed π_L acts "
                             "without noise, so a last fine-tuning may lower it to train the policy that runs")
    parser.add_argument("--velocity-scale", type=float, default=RewardWeights().velocity_scale, metavar="M_S",
                        help="the velocity kernel's scale in r_vcmd = psi(||v - v_cmd||^2 / scale^2) [m/s]: errors "
                             "well below it are hardly paid (psi is flat to the 4th power); lower it to pay for "
                             f"precision in a fine-tuning (default: {RewardWeights().velocity_scale})")
    parser.add_argument("--velocity-linear", type=float, default=RewardWeights().velocity_linear, metavar="W",
                        help="subtract W x ||v - v_cmd|| from r_vcmd (ours): a gradient at every velocity error, "
                             "where the kernel is flat near zero and beyond ~0.8 m/s off (default: "
                             f"{RewardWeights().velocity_linear}, the paper's r_vcmd)")
    parser.add_argument("--velocity-linear-norm", type=int, choices=(1, 2), default=RewardWeights().velocity_linear_norm,
                        help="the norm of --velocity-linear's error: 2, Euclidean, or 1, |e_x| + |e_y| + |e_yaw| "
                             "(the sum cmd_err measures), which pays a small error on one axis beside a large one "
                             f"on another (default: {RewardWeights().velocity_linear_norm})")
    parser.add_argument("--swing-height-scale", type=float, metavar="M",
                        help="add the feet's height error divided by M [m], squared, to r_f (ours), so that a "
                             "swing foot left on the ground costs more than its contact mismatch (default: off, "
                             "the paper's r_f)")
    parser.add_argument("--swing-height-floor", type=float, metavar="Z",
                        help="with --swing-height-scale: pay only a foot below min(z_ref, Z) [m], one-sided, so "
                             "swing feet clear Z without every gait being asked to jump to its apex (default: off)")
    parser.add_argument("--flat-share", type=float, default=0.0, metavar="F",
                        help="with a terrain curriculum (recipes rough, robust): the share of robots held on its "
                             "flat band, so that flat ground stays in the training mix (default: 0)")
    parser.add_argument("--rough-speed-limit", type=float, metavar="V",
                        help="with a terrain curriculum: command robots on its bands rougher than h1 |v_x| <= V "
                             "[m/s] at most, so that the top speeds are learnt where they are asked for (default: "
                             "no limit)")
    parser.add_argument("--zero-speed-share", type=float, metavar="F",
                        help="the share of commands with v_x = 0 (turning, stepping in place or sideways), over "
                             "the recipe's; raise it when a policy drifts at standstill in the moving gaits "
                             f"(default: the recipe's, {CommandConfig().zero_speed_share})")
    parser.add_argument("--fast-share", type=float, metavar="F",
                        help="the share of moving commands with v_x from the top quarter of the gait's range, "
                             "so that top speeds are trained more often than uniform draws do (default: the recipe's, "
                             f"{CommandConfig().fast_share})")
    parser.add_argument("--sideways-share", type=float, metavar="F",
                        help="with per-gait ranges (recipes rough, robust): the share of commands that are "
                             "sideways steps, v_x = ω_z = 0 and |v_y| from the top half of the gait's range "
                             f"(default: the recipe's, {CommandConfig().sideways_share})")
    parser.add_argument("--command-reach", type=float, metavar="R",
                        help="start the command curriculum at reach R of the per-gait ranges (1: the whole "
                             "range) instead of the recipe's; for a fine-tuning from deployment weights, which "
                             "keep no curriculum state, of a policy that already tracks the whole range "
                             "(default: the recipe's, or a resumed checkpoint's own)")
    parser.add_argument("--gait-weight", action="append", default=[], metavar="GAIT=W",
                        help="draw GAIT W times as often as a gait not named (repeatable, e.g. --gait-weight "
                             "pronk=2), so that a gait that falls more gets more of the samples (default: every "
                             "gait alike, Table 4)")
    parser.add_argument("--backward-fraction", type=float, metavar="B",
                        help="also ask for v_x < 0: v_x ~ U(-B x_max, x_max) instead of U(0, x_max), so that "
                             "standstill lies inside the trained range (default: the recipe's, "
                             f"{CommandConfig().backward_fraction})")
    parser.add_argument("--stance-feet", choices=STANCE_FEET,
                        help="where the scheduler holds a stance foot's reference: base (relative to the base, "
                             "which charges r_f for the distance the base moves over a stance) or ground (where "
                             "it landed: the paper's world-frame references); recorded in the policy file, which "
                             "evaluation and the stack then run with (default: base; a resumed run keeps its own)")
    parser.add_argument("--critic-warmup", type=int, metavar="K",
                        help="iterations that train the critic alone before the actor moves (default: "
                             f"{DEFAULT_CRITIC_WARMUP} from deployment weights, else 0)")
    parser.add_argument("--precision", choices=PRECISIONS, default="fp32",
                        help="fp32: the PPO update in float32; bf16: under bfloat16 autocast (rsl_rl's mixed "
                             "precision), faster on CPUs with AMX; see docs/design.md, 'Training throughput' "
                             "(default: fp32)")
    parser.add_argument("--symmetry", action="store_true",
                        help="train on each mini-batch and its left-right mirror image (rsl_rl's symmetry "
                             "augmentation; the update takes about twice as long)")
    parser.add_argument("--runs-dir", type=Path, default=Path("runs"), help="where new runs go (default: runs/)")
    return parser


def distributed_rank() -> tuple[int, int, int]:
    """(world size, global rank, local rank) as torchrun sets them; (1, 0, 0) without it."""
    return (int(os.environ.get("WORLD_SIZE", "1")), int(os.environ.get("RANK", "0")),
            int(os.environ.get("LOCAL_RANK", "0")))


def run_sessions(run_dir: Path) -> list[dict]:
    provenance = run_dir / "provenance.json"
    return json.loads(provenance.read_text())["sessions"] if provenance.is_file() else []


def resumed_setting(run_dir: Path, key: str, asked: str | None, default: str,
                    parser: argparse.ArgumentParser) -> str:
    """A setting a resumed run continues with (its recipe, its stance_feet): its last session's,
    ``default`` for sessions from before it was recorded; asking for another one is an error."""
    sessions = run_sessions(run_dir)
    own = sessions[-1].get(key, default) if sessions else (asked or default)
    if asked is not None and asked != own:
        parser.error(f"--resume {run_dir}: that run trains with --{key.replace('_', '-')} {own}, not {asked}; "
                     "start a new run from its checkpoint with --init-from")
    return own


def write_session(path: Path, session: dict, new: bool) -> None:
    """Append ``session`` to the run's provenance.json (``new``), or replace its last entry."""
    record = json.loads(path.read_text()) if path.exists() else {"sessions": []}
    if new:
        record["sessions"].append(session)
    else:
        record["sessions"][-1] = session
    path.write_text(json.dumps(record, indent=2))


def learn_until_stopped(runner, run_dir: Path, iterations: int, resumed: bool) -> bool:
    """rsl_rl's learn, ended by its last iteration or by Ctrl-C / SIGTERM (then False only for
    non-finite numbers: nothing is saved, the newest checkpoint is the last made from finite ones)."""
    try:
        runner.learn(num_learning_iterations=iterations, init_at_random_ep_len=not resumed)
    except KeyboardInterrupt:
        print(f"[train] interrupted at iteration {runner.current_learning_iteration}; saving", flush=True)
    except FloatingPointError as error:
        newest = latest_checkpoint(run_dir)
        print(f"[train] error: {error} at iteration {runner.current_learning_iteration}; stopped without "
              f"saving. Newest checkpoint: {newest or 'none'}", file=sys.stderr, flush=True)
        return False
    return True


def session_totals(runner, start_iteration: int, samples_per_iteration: int, wall: float) -> dict:
    """The figures a finished session adds to its provenance record."""
    samples = samples_per_iteration * (runner.current_learning_iteration - start_iteration + 1)  # both ends count
    return {"end_iteration": runner.current_learning_iteration, "samples": samples,
            "wall_time_s": round(wall, 1), "samples_per_s": round(samples / max(wall, 1e-9))}


def stop_on_sigterm() -> None:
    """SIGTERM (a job scheduler, ``kill``) stops training like Ctrl-C: the run saves and exports."""
    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)


def gait_weights(pairs: list[str], parser: argparse.ArgumentParser) -> tuple[float, ...]:
    """The weights of --gait-weight GAIT=W, one per gait, 1 for a gait not named."""
    weights = [1.0] * NUM_GAITS
    for pair in pairs:
        name, sep, value = pair.partition("=")
        try:
            gait, weight = parse_gait(name), float(value)
        except ValueError as error:
            parser.error(f"--gait-weight {pair}: {error if sep else 'expected GAIT=W'}")
        if not (math.isfinite(weight) and weight >= 0):
            parser.error(f"--gait-weight {pair}: the weight must be a finite number >= 0")
        weights[gait] = weight
    if sum(weights) == 0:
        parser.error("--gait-weight: at least one gait needs a weight > 0")
    return tuple(weights)


def command_overrides(commands: CommandConfig, args: argparse.Namespace,
                      parser: argparse.ArgumentParser) -> CommandConfig:
    """The recipe's commands with the shares given on the command line; a bad value is a usage error."""
    given = {name: getattr(args, name) for name in ("zero_speed_share", "fast_share", "sideways_share",
                                                     "backward_fraction")
             if getattr(args, name) is not None}
    if args.gait_weight:
        given["gait_weights"] = gait_weights(args.gait_weight, parser)
    try:
        return replace(commands, **given)
    except ValueError as error:
        parser.error(f"--{str(error).replace('_', '-')}")


def main(argv: list[str] | None = None) -> int:
    given = sys.argv[1:] if argv is None else list(argv)
    if given[:1] == ["gait"]:   # π_G has its own options (lta_policies.train_gait)
        from lta_policies.train_gait import main as train_gait

        return train_gait(given[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.policy == "gait":
        parser.error("π_G's options follow the word gait: python -m lta_policies.train gait [options]")
    if args.envs < 1 or args.steps < 1 or args.iterations < 1 or args.threads < 1 or args.save_interval < 1:
        parser.error("--envs, --steps, --iterations, --threads and --save-interval must be >= 1")
    if not args.learning_rate > 0:
        parser.error(f"--learning-rate must be > 0, got {args.learning_rate:g}")
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        parser.error("--device cuda asked for, but torch sees no CUDA device")
    if not (math.isfinite(args.velocity_scale) and args.velocity_scale > 0.0):
        parser.error(f"--velocity-scale must be a finite number > 0, got {args.velocity_scale}")
    if not (math.isfinite(args.velocity_linear) and args.velocity_linear >= 0.0):
        parser.error(f"--velocity-linear must be a finite number >= 0, got {args.velocity_linear}")
    if args.swing_height_scale is not None and not (math.isfinite(args.swing_height_scale)
                                                    and args.swing_height_scale > 0.0):
        parser.error(f"--swing-height-scale must be a finite number > 0, got {args.swing_height_scale}")
    if args.swing_height_floor is not None:
        if args.swing_height_scale is None:
            parser.error("--swing-height-floor needs --swing-height-scale (it shapes that term)")
        if not (math.isfinite(args.swing_height_floor) and args.swing_height_floor > 0.0):
            parser.error(f"--swing-height-floor must be a finite height > 0 [m], got {args.swing_height_floor}")
    limit = args.rough_speed_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        parser.error(f"--rough-speed-limit must be a finite speed > 0 [m/s], got {args.rough_speed_limit}")
    if not (math.isfinite(args.flat_share) and 0.0 <= args.flat_share < 1.0):
        parser.error(f"--flat-share must lie in [0, 1), got {args.flat_share}")
    if not (math.isfinite(args.entropy_coef) and args.entropy_coef >= 0.0):
        parser.error(f"--entropy-coef must be a finite number >= 0, got {args.entropy_coef}")
    if not (math.isfinite(args.min_std) and 0.0 < args.min_std <= INIT_STD):
        parser.error(f"--min-std must lie in (0, {INIT_STD:g}] (the initial std), got {args.min_std}")
    if args.resume and args.init_from:
        parser.error("--resume and --init-from exclude each other")
    if args.init_from and not args.init_from.is_file():
        parser.error(f"--init-from: no such checkpoint {args.init_from}")
    from_weights = bool(args.init_from) and is_deployment_file(args.init_from)
    warmup = args.critic_warmup if args.critic_warmup is not None else (DEFAULT_CRITIC_WARMUP if from_weights else 0)
    if not 0 <= warmup < args.iterations:
        parser.error(f"--critic-warmup must lie in [0, --iterations), got {warmup}")
    if args.precision == "bf16" and not bf16_is_fast(args.device):
        print(f"[train] warning: no bfloat16 hardware on {args.device}; --precision bf16 will be slow", flush=True)
    world, rank, local_rank = distributed_rank()
    device = args.device
    if world > 1:
        # rsl_rl's multi-GPU training: one process per GPU, gradients all-reduced over NCCL.
        if not args.device.startswith("cuda"):
            parser.error(f"WORLD_SIZE={world}: multi-process training runs one process per GPU; add --device cuda")
        device = f"cuda:{local_rank}"
    checkpoint = args.init_from
    if args.resume:
        checkpoint = latest_checkpoint(args.resume)
        if checkpoint is None:
            parser.error(f"no model_<it>.pt checkpoint in {args.resume}")
        run_dir = args.resume
        args.recipe = resumed_setting(run_dir, "recipe", args.recipe, DEFAULT_RECIPE, parser)
        args.stance_feet = resumed_setting(run_dir, "stance_feet", args.stance_feet, DEFAULT_STANCE_FEET, parser)
        if args.seed is None:   # the run's own seed, as its first session had it
            args.seed = next((int(s["seed"]) for s in run_sessions(run_dir) if s.get("seed") is not None), 0)
    else:
        run_dir = args.runs_dir / time.strftime(f"{args.policy}_{args.variant}_%Y%m%d_%H%M%S")
    args.recipe = args.recipe or DEFAULT_RECIPE
    args.seed = 0 if args.seed is None else args.seed
    commands = command_overrides(RECIPES[args.recipe][1], args, parser)
    check_command_reach(args.command_reach, commands, bool(args.resume), parser)
    for flag, value in (("--flat-share", args.flat_share), ("--rough-speed-limit", args.rough_speed_limit)):
        if value and RECIPES[args.recipe][0] != "curriculum":   # before the run's directory exists
            parser.error(f"{flag} needs a terrain curriculum; the {args.recipe!r} recipe trains on "
                         f"{RECIPES[args.recipe][0]!r}")
    lead = rank == 0  # only rank 0 logs, checkpoints and writes the run's files
    if lead:
        run_dir.mkdir(parents=True, exist_ok=True)

    seed = args.seed + rank  # each rank its own robots and noise
    torch.manual_seed(seed)
    torch.set_num_threads(args.threads)
    terrain = RECIPES[args.recipe][0]
    env_cfg = LocomotionEnvConfig(num_envs=args.envs, variant=args.variant, threads=args.threads,
                                  seed=seed, device=device, terrain=terrain, commands=commands,
                                  weights=RewardWeights(velocity_scale=args.velocity_scale,
                                                        velocity_linear=args.velocity_linear,
                                                        velocity_linear_norm=args.velocity_linear_norm,
                                                        swing_height_scale=args.swing_height_scale,
                                                        swing_height_floor=args.swing_height_floor),
                                  flat_share=args.flat_share, rough_speed_limit=args.rough_speed_limit,
                                  stance_feet=args.stance_feet or DEFAULT_STANCE_FEET)
    env = LocomotionEnv(env_cfg)
    runner = make_runner(env, steps=args.steps, log_dir=str(run_dir) if lead else None, device=device,
                         save_interval=args.save_interval, learning_rate=args.learning_rate,
                         experiment_name=f"lta_{args.policy}_{args.variant}", precision=args.precision,
                         symmetry=args.symmetry, entropy_coef=args.entropy_coef, min_std=args.min_std)
    save_with_curricula(runner, env)
    start_iteration = 0
    if checkpoint is not None:
        if lead:
            print(f"[train] {'resuming' if args.resume else 'starting'} {run_dir} from {checkpoint}", flush=True)
        if from_weights:
            load_deployed_actor(runner, checkpoint)
        else:
            # A fine-tuning from a checkpoint goes on at its terrain levels and command reach too.
            restore_curricula(env, runner.load(str(checkpoint), map_location=device), checkpoint)
            # The loaded optimiser state carries its own learning rate; the fixed schedule never resets it.
            for group in runner.alg.optimizer.param_groups:
                group["lr"] = args.learning_rate
            runner.alg.learning_rate = args.learning_rate
        start_iteration = runner.current_learning_iteration
    if args.command_reach is not None:   # after a checkpoint's own reach, which it replaces
        env.commands.reach = args.command_reach
    samples_per_iteration = args.envs * args.steps * world
    if lead:
        (run_dir / "config.json").write_text(json.dumps({"env": asdict(env_cfg), "runner": runner.cfg,
                                                         "world_size": world}, indent=2, default=str))
        print(f"[train] {args.policy}/{args.variant}: {args.envs} envs x {args.steps} steps"
              f"{f' x {world} processes' if world > 1 else ''} = {samples_per_iteration} samples per iteration, "
              f"{args.iterations} iterations on {device} with {args.threads} threads, {args.precision} -> {run_dir}; "
              f"a checkpoint every {args.save_interval} (--resume {run_dir} continues from the newest)", flush=True)
    stop_on_sigterm()
    started = time.time()
    session = {
        "command": " ".join([Path(sys.executable).name, "-m", "lta_policies.train", *(argv or sys.argv[1:])]),
        "commit": git_commit(), "seed": args.seed, "start_iteration": start_iteration,
        "init_from": str(args.init_from) if args.init_from else None, "recipe": args.recipe,
        "critic_warmup": warmup, "device": device, "threads": args.threads, "world_size": world,
        "learning_rate": args.learning_rate, "precision": args.precision, "symmetry": args.symmetry,
        "entropy_coef": args.entropy_coef, "min_std": args.min_std, "velocity_scale": args.velocity_scale,
        "velocity_linear": args.velocity_linear, "velocity_linear_norm": args.velocity_linear_norm,
        "flat_share": args.flat_share, "rough_speed_limit": args.rough_speed_limit,
        "zero_speed_share": commands.zero_speed_share,
        "fast_share": commands.fast_share, "sideways_share": commands.sideways_share,
        "backward_fraction": commands.backward_fraction, "gait_weights": commands.gait_weights,
        "start_command_reach": env.command_reach,
        "swing_height_scale": args.swing_height_scale,
        "swing_height_floor": args.swing_height_floor, "stance_feet": env_cfg.stance_feet,
        "started_at": round(started, 1),
        "end_iteration": None,   # filled in when the session ends; a killed session keeps None
    }
    provenance_path = run_dir / "provenance.json"
    if lead:
        # Written now, so that a run killed before its end still says where it came from.
        write_session(provenance_path, session, new=True)
    if warmup:
        if lead:
            print(f"[train] critic warm-up: the first {warmup} iterations hold the actor", flush=True)
        freeze_actor(runner, warmup)
    if not learn_until_stopped(runner, run_dir, args.iterations, bool(args.resume)):
        return 1
    wall = time.time() - started
    if not lead:
        return 0
    runner.save(str(run_dir / f"model_{runner.current_learning_iteration}.pt"))
    export_actor(runner, run_dir / "actor.pt", variant=args.variant, stance_feet=env_cfg.stance_feet)

    physics_share = env.timing["physics"] / max(sum(env.timing.values()), 1e-9)
    session.update({**session_totals(runner, start_iteration, samples_per_iteration, wall),
                    "env_physics_share": round(physics_share, 3),
                    # The commands this policy knows: `run` sets its /cmd_vel limits from them.
                    **({"command_reach": env.command_reach} if env.command_reach is not None else {})})
    write_session(provenance_path, session, new=False)
    print(f"[train] done in {wall / 60:.1f} min; deployment weights: {run_dir / 'actor.pt'}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
