"""Training throughput: samples per second of whole PPO iterations, beside a baseline commit.

    python -m lta_policies.benchmark [--threads 1,2] [--baseline COMMIT | --no-baseline]
        [--precision fp32[,bf16]] [--rounds 3] [--iterations 8] [--warmup 2] [--policy shipped|fresh]
        [--profile] [--check-identical]

Each measurement is one process running the training script's own runner (lta_policies.train,
rsl_rl's OnPolicyRunner, TensorBoard on) at the training defaults (256 envs x 24 steps, 4 epochs
of 4 mini-batches): ``--warmup`` iterations, then ``--iterations`` timed ones, collection and
update together. It reports samples per second and the split of an iteration: physics (MuJoCo),
the rest of the env step (noise, estimator, scheduler, rewards, observations), policy inference
(sampling actions and values), the PPO update, and the rest (storage, returns, logging).

The baseline is the same measurement on another commit's packages, extracted with ``git
archive`` and put first on PYTHONPATH. Rounds alternate baseline and this tree, so both meet the
same machine load; the ratio is the median of the rounds' ratios. ``--precision fp32,bf16``
measures this tree once per precision of the PPO update (train --precision). ``--check-identical``
first steps both trees' envs through the same 1100 ticks (the shipped π_L's actions plus seeded
noise; falls and the 10 s time-outs included) and compares observations, rewards and resets bit for bit,
then trains 3 iterations in each tree and compares the networks and the optimiser state.
``--profile`` adds one untimed measurement of this tree under cProfile and prints its top costs.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

import numpy as np

# The tree as it was when this benchmark began to measure whole iterations (issue "Twice the
# training samples per hour"): the figure every later speed-up is compared with.
DEFAULT_BASELINE = "4fbfed7"
PACKAGES = ("lta_sim", "lta_estimator", "lta_bgs", "lta_policies", "lta_bringup")
SPLIT = ("physics", "env_rest", "policy", "update", "other")
SPLIT_NAMES = {"physics": "physics", "env_rest": "rest of env step", "policy": "policy inference",
               "update": "PPO update", "other": "other"}
WORKER = Path(__file__).with_name("iteration_worker.py")
REPO = Path(__file__).resolve().parents[4]


def extract_tree(commit: str, into: Path) -> Path:
    """The ros2_ws/src of ``commit``, unpacked under ``into``; returns the src folder."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", commit, "ros2_ws/src"],
                             capture_output=True)
    if archive.returncode != 0:
        raise SystemExit(f"benchmark: cannot read commit {commit!r} from {REPO}: "
                         f"{archive.stderr.decode().strip()} (--no-baseline measures this tree alone)")
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    return into / "ros2_ws" / "src"


def resolve_commit(commit: str) -> str:
    out = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", commit], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else commit


def tree_environment(src: Path | None) -> dict:
    """This process's environment, with ``src``'s packages first on PYTHONPATH (None: unchanged)."""
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(src / p) for p in PACKAGES] + [env.get("PYTHONPATH", "")])
    return env


def run_worker(spec: dict, src: Path | None) -> dict:
    """Run one measurement in a fresh process; ``src`` None: this tree's packages."""
    env = tree_environment(src)
    out = subprocess.run([sys.executable, str(WORKER), json.dumps(spec)], capture_output=True, text=True, env=env)
    lines = out.stdout.strip().splitlines()
    if out.returncode != 0 or not lines:
        raise SystemExit(f"benchmark: the measurement failed ({'baseline' if src else 'this tree'}):\n"
                         f"{out.stderr[-3000:]}")
    result = json.loads(lines[-1])
    expected = (src / "lta_policies" / "lta_policies") if src else Path(__file__).parent
    if Path(result["lta_policies"]).resolve() != expected.resolve():
        raise SystemExit(f"benchmark: the worker imported {result['lta_policies']}, not {expected}")
    return result


def check_identical(src: Path, threads: int, seed: int, robots: int = 64, ticks: int = 1100,
                    train_envs: int = 32) -> list[str]:
    """Compare the env (``robots`` over ``ticks``: past the 10 s time-out) and 3 training iterations
    (``train_envs`` robots) of this tree with ``src``'s; raise SystemExit where they differ."""
    findings = []
    with tempfile.TemporaryDirectory() as tmp:
        traces = []
        for tree in (src, None):
            spec = {"mode": "trace", "threads": threads, "envs": robots, "steps": ticks, "seed": seed,
                    "out": str(Path(tmp) / f"{'baseline' if tree else 'current'}.npz")}
            run_worker(spec, tree)
            traces.append(np.load(spec["out"]))
        old, new = traces
        differ = [k for k in old.files if not np.array_equal(old[k], new[k])]
        if differ:
            raise SystemExit(f"benchmark: the env is NOT bit-identical to the baseline: {', '.join(differ)} differ")
        findings.append(f"env bit-identical: observations, rewards and resets of {robots} robots over {ticks} "
                        f"ticks ({int(old['dones'].sum())} resets)")
        states = [train_briefly(tree, Path(tmp) / side, threads, seed, train_envs)
                  for side, tree in (("b", src), ("c", None))]
        differ = [k for k in states[0] if not all_equal(states[0][k], states[1][k])]
        if differ:
            raise SystemExit(f"benchmark: training is NOT bit-identical to the baseline: {', '.join(differ)} differ")
        findings.append(f"training bit-identical: actor, critic and Adam state after 3 PPO iterations "
                        f"({train_envs} envs)")
    return findings


def train_briefly(src: Path | None, runs: Path, threads: int, seed: int, envs: int) -> dict:
    """The state of a 3-iteration ``python -m lta_policies.train`` run of that tree."""
    import torch

    env = tree_environment(src)
    command = [sys.executable, "-m", "lta_policies.train", "locomotion", "--envs", str(envs), "--iterations", "3",
               "--threads", str(threads), "--seed", str(seed), "--save-interval", "1", "--runs-dir", str(runs)]
    out = subprocess.run(command, capture_output=True, text=True, env=env, cwd=runs.parent)
    if out.returncode != 0:
        raise SystemExit(f"benchmark: training failed ({'baseline' if src else 'this tree'}):\n{out.stderr[-3000:]}")
    (run,) = runs.iterdir()
    saved = torch.load(run / "model_2.pt", map_location="cpu", weights_only=False)
    # Adam's moments and step counts; its param_groups name the implementation (foreach), not values.
    return {"actor": saved["actor_state_dict"], "critic": saved["critic_state_dict"],
            "adam": saved["optimizer_state_dict"]["state"]}


def all_equal(a, b) -> bool:
    """Nested dicts and lists of tensors, equal bit for bit."""
    import torch

    if isinstance(a, dict):
        return a.keys() == b.keys() and all(all_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(all_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, torch.Tensor):
        return a.dtype == b.dtype and torch.equal(a, b)
    return a == b


def measure(args: argparse.Namespace, baseline_src: Path | None) -> tuple[list[dict], str | None]:
    rows = []
    for threads in args.threads:
        spec = {"mode": "iterations", "threads": threads, "envs": args.envs, "steps": args.steps,
                "iterations": args.iterations, "warmup": args.warmup, "seed": args.seed,
                "policy": args.policy, "profile": False, "precision": "fp32"}
        sides = ([("baseline", "fp32", baseline_src)] if baseline_src else []) + [
            (f"current {p}", p, None) for p in args.precision]
        rounds = []
        for r in range(args.rounds):
            pair = {}
            for side, precision, src in sides:
                pair[side] = run_worker(dict(spec, precision=precision), src)
                print(f"  threads {threads} round {r + 1}/{args.rounds} {side:>13}: "
                      f"{pair[side]['samples_per_s']:7.0f} samples/s", file=sys.stderr, flush=True)
            rounds.append(pair)
        rows.append({"threads": threads, "rounds": rounds, "sides": [side for side, _, _ in sides]})
    profile = None
    if args.profile:
        spec = dict(spec, threads=max(args.threads), profile=True, precision=args.precision[0])
        profile = run_worker(spec, None)["profile"]
    return rows, profile


def side_label(side: str, baseline: str | None) -> str:
    """"baseline <commit>" or "this tree, <precision>" for a side key ("baseline", "current fp32")."""
    return f"baseline {baseline}" if side == "baseline" else f"this tree, {side.split()[1]}"


def report(rows: list[dict], profile: str | None, baseline: str | None, args: argparse.Namespace) -> str:
    lines = [f"Whole PPO iterations, {args.envs} envs x {args.steps} steps, policy {args.policy}; "
             f"median of {args.rounds} rounds of {args.iterations} iterations (samples/s)", ""]
    for row in rows:
        lines.append(f"{row['threads']} thread{'s' if row['threads'] > 1 else ''}:")
        for side in row["sides"]:
            rate = [p[side]["samples_per_s"] for p in row["rounds"]]
            label = side_label(side, baseline)
            line = f"  {label:<20} {statistics.median(rate):7.0f}"
            if side != "baseline" and baseline:
                ratios = [p[side]["samples_per_s"] / p["baseline"]["samples_per_s"] for p in row["rounds"]]
                line += (f"   {statistics.median(ratios):.2f}x the baseline (rounds: "
                         + ", ".join(f"{r:.2f}" for r in ratios) + ")")
            lines.append(line)
    lines += ["", "Where an iteration goes (median seconds, share):"]
    for row in rows:
        for side in row["sides"]:
            split = {k: statistics.median(p[side]["split_s"][k] for p in row["rounds"]) for k in SPLIT}
            total = sum(split.values())
            cpu = statistics.median(p[side]["cpu_s_per_ksample"] for p in row["rounds"])
            label = side_label(side, baseline)
            lines.append(f"  {row['threads']}t {label:<20} {total:5.3f} s: "
                         + ", ".join(f"{SPLIT_NAMES[k]} {split[k]:.3f} ({100 * split[k] / total:.0f}%)" for k in SPLIT)
                         + f"; CPU {cpu:.3f} s per 1000 samples")
    if profile:
        lines += ["", f"Top costs of this tree ({max(args.threads)} threads, {args.precision[0]}, one untimed "
                      f"measurement under cProfile):", profile]
    return "\n".join(lines)


def precision_list(text: str) -> list[str]:
    values = text.split(",")
    if not values or any(v not in ("fp32", "bf16") for v in values):
        raise argparse.ArgumentTypeError(f"expected fp32 and/or bf16, comma-separated; got {text!r}")
    return values


def thread_list(text: str) -> list[int]:
    try:
        values = [int(t) for t in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"thread counts must be >= 1, got {text!r}")
    return values


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=thread_list, default=[1, 2],
                        help="comma-separated thread counts, MuJoCo and torch alike (default: 1,2)")
    parser.add_argument("--baseline", default=DEFAULT_BASELINE, metavar="COMMIT",
                        help=f"commit to compare with (default: {DEFAULT_BASELINE}, the tree before the speed-ups)")
    parser.add_argument("--no-baseline", action="store_true", help="measure this tree alone")
    parser.add_argument("--precision", type=precision_list, default=["fp32"],
                        help="this tree's PPO update precision(s), e.g. fp32,bf16 (default: fp32, as training)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating baseline/this-tree rounds (default: 3)")
    parser.add_argument("--iterations", type=int, default=8, help="timed PPO iterations per measurement (default: 8)")
    parser.add_argument("--warmup", type=int, default=2, help="untimed iterations first (default: 2)")
    parser.add_argument("--envs", type=int, default=256, help="robots (default: 256, as training)")
    parser.add_argument("--steps", type=int, default=24, help="steps per env and iteration (default: 24, as training)")
    parser.add_argument("--policy", choices=("shipped", "fresh"), default="shipped",
                        help="shipped: start from the shipped π_L, robots walk as in fine-tuning; fresh: a new "
                             "policy, robots fall and reset often, as in the first iterations (default: shipped)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env and torch (default: 0)")
    parser.add_argument("--profile", action="store_true", help="print this tree's top costs")
    parser.add_argument("--check-identical", action="store_true",
                        help="first check that this tree's env is bit-identical to the baseline's")
    args = parser.parse_args(argv)
    if min(args.rounds, args.iterations, args.envs, args.steps) < 1 or args.warmup < 0:
        parser.error("--rounds, --iterations, --envs and --steps must be >= 1, --warmup >= 0")
    if args.check_identical and args.no_baseline:
        parser.error("--check-identical needs a baseline")

    with tempfile.TemporaryDirectory(prefix="lta-baseline-") as tmp:
        baseline = None if args.no_baseline else resolve_commit(args.baseline)
        src = extract_tree(args.baseline, Path(tmp)) if baseline else None
        if args.check_identical:
            for finding in check_identical(src, max(args.threads), args.seed):
                print(finding, flush=True)
        rows, profile = measure(args, src)
    print(report(rows, profile, baseline, args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
