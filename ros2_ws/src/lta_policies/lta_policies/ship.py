"""Make a training checkpoint the policy the project ships, with its provenance.

    python -m lta_policies.ship RUN_DIR [--checkpoint model_N.pt] [--name pi_L_bio]
        [--command "the command that trained it"]

Exports the actor and its observation normaliser (lta_policies/data/<name>.pt, loadable with
``load_actor``), evaluates it per gait (``lta_policies.evaluate``) and writes
lta_policies/data/<name>.json: run, checkpoint, iteration, samples, wall time, seed, commit,
command and the evaluation figures.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import torch

from lta_policies import DATA_DIR
from lta_policies.evaluate import evaluate, format_result
from lta_policies.ppo_config import export_actor
from lta_policies.train import latest_checkpoint



def run_commit(run_dir: Path) -> str:
    """The commit rsl_rl recorded at the run's start, "-dirty" if files were modified (the diff is in
    run_dir/git/*.diff); "unknown" if none."""
    for diff in sorted((run_dir / "git").glob("*.diff")):
        text = diff.read_text()
        match = re.search(r"--- git commit ---\s+([0-9a-f]{7,40})", text)
        if match:
            return match.group(1) + ("-dirty" if "modified:" in text else "")
    return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.ship", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a training run directory (runs/locomotion_bio_...)")
    parser.add_argument("--checkpoint", type=Path, help="checkpoint to ship (default: the newest in RUN_DIR)")
    parser.add_argument("--name", default="pi_L_bio", help="file name in lta_policies/data (default: pi_L_bio)")
    parser.add_argument("--out-dir", type=Path, default=DATA_DIR, help="where to write (default: lta_policies/data)")
    parser.add_argument("--command", help="the training command, when the run has no provenance.json")
    parser.add_argument("--robots-per-gait", type=int, default=8, help="evaluation robots per gait (default: 8)")
    parser.add_argument("--seconds", type=float, default=10.0, help="evaluation length (default: 10 s)")
    args = parser.parse_args(argv)

    config_path = args.run_dir / "config.json"
    if not config_path.is_file():
        parser.error(f"{args.run_dir} is not a training run (no config.json)")
    checkpoint = args.checkpoint or latest_checkpoint(args.run_dir)
    if checkpoint is None or not checkpoint.is_file():
        parser.error(f"no checkpoint to ship in {args.run_dir}")
    config = json.loads(config_path.read_text())
    env_cfg, steps = config["env"], config["runner"]["num_steps_per_env"]
    blob = torch.load(checkpoint, map_location="cpu", weights_only=True)
    iteration = int(blob["iter"])
    provenance_path = args.run_dir / "provenance.json"
    sessions = json.loads(provenance_path.read_text())["sessions"] if provenance_path.exists() else []
    command = args.command or (sessions[0]["command"] if sessions else None)
    if command is None:
        parser.error("the run has no provenance.json: say how it was trained with --command")

    args.out_dir.mkdir(parents=True, exist_ok=True)
    weights = args.out_dir / f"{args.name}.pt"
    export_actor(blob, weights)
    result = evaluate(weights, env_cfg["variant"], args.robots_per_gait, args.seconds, seed=123, threads=2)
    print(format_result(result))
    record = {
        "weights": weights.name,
        "run": args.run_dir.name,
        "checkpoint": checkpoint.name,
        "iteration": iteration,
        "samples": (iteration + 1) * env_cfg["num_envs"] * steps,
        "wall_time_s": round(checkpoint.stat().st_mtime - config_path.stat().st_mtime, 1),
        "seed": env_cfg["seed"],
        "commit": run_commit(args.run_dir),
        "command": command,
        "machine": f"{env_cfg['threads']} MuJoCo threads, torch device {env_cfg['device']}",
        "evaluation_command": f"python -m lta_policies.evaluate locomotion --policy {weights.name} --protocol gaits "
                              f"--variant {env_cfg['variant']} --robots-per-gait {args.robots_per_gait} "
                              f"--seconds {args.seconds:g} --seed 123",
        "evaluation": {**result, "actor": weights.name},
    }
    (args.out_dir / f"{args.name}.json").write_text(json.dumps(record, indent=2))
    print(f"[ship] {weights} ({weights.stat().st_size / 1e6:.2f} MB) and {args.name}.json written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
