"""Make a training checkpoint the policy the project ships, with its provenance.

    python -m lta_policies.ship RUN_DIR [--checkpoint model_N.pt] [--name pi_L_bio]
        [--command "the command that trained it"]

Exports the actor and its observation normaliser (lta_policies/data/<name>.pt, loadable with
``load_actor``, its π_L variant recorded in it), evaluates it per gait (``lta_policies.evaluate``)
and writes lta_policies/data/<name>.json: variant, run, checkpoint, iteration, samples, wall time, seed, commit,
command and the evaluation figures. A run started with ``train --init-from`` is traced back to
the run it came from (or to the shipped weights it started from, and their own stages): the JSON lists every stage (run, iterations, command, commit, wall time) and
sums samples and wall time over them. ``--fig3a DIR`` also runs the Figure 3a study into DIR and
records its per-terrain summary.

A π_G run (``train gait``, its config.json says "policy": "gait") ships the same way, by default as
lta_policies/data/pi_G_<variant>.pt: the actor (o_G -> 8 logits, the gait is their argmax),
checked with ``load_gait_policy``, and a JSON with the stages, the frozen π_L (file and sha256) and
a short check of the deterministic π_G on flat ground and h2 (gait usage, falls, stand share at
zero command, the four metrics, r_G).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import torch

from lta_bgs.scheduler import DEFAULT_STANCE_FEET
from lta_policies import DATA_DIR
from lta_policies.evaluate import actor_from_file, evaluate, format_result
from lta_policies.ppo_config import export_actor
from lta_policies.recipes import DEFAULT_RECIPE, saved_reach
from lta_policies.train import checkpoint_iterations, latest_checkpoint
from lta_policies.warm_start import is_deployment_file



def run_commit(run_dir: Path) -> str:
    """The commit rsl_rl recorded at the run's start, "-dirty" if files were modified (the diff is in
    run_dir/git/*.diff); "unknown" if none."""
    for diff in sorted((run_dir / "git").glob("*.diff")):
        text = diff.read_text()
        match = re.search(r"--- git commit ---\s+([0-9a-f]{7,40})", text)
        if match:
            return match.group(1) + ("-dirty" if "modified:" in text else "")
    return "unknown"


def session_wall_time(session: dict, end_iteration: int, run_dir: Path) -> float:
    """Wall time a training session spent up to ``end_iteration``; a session killed before it
    could record its end is timed by its newest checkpoint up to there."""
    start = session["start_iteration"]
    if session.get("end_iteration") is None:
        saved = [i for i in checkpoint_iterations(run_dir) if start <= i <= end_iteration]
        if not saved or "started_at" not in session:
            return 0.0
        return (run_dir / f"model_{saved[-1]}.pt").stat().st_mtime - session["started_at"]
    share = (end_iteration - start) / max(session["end_iteration"] - start, 1)
    return session["wall_time_s"] * min(1.0, max(0.0, share))


def session_steps(session: dict, steps: int) -> int:
    """Samples per iteration of a training session: from its own record when it ended (a resumed
    session may run another --envs than the run's config.json, which the last session wrote),
    else ``steps``."""
    if session.get("samples") and session.get("end_iteration") is not None:
        return session["samples"] // (session["end_iteration"] - session["start_iteration"] + 1)
    return steps


def trained_it(session: dict, end_iteration: int, checkpoint: Path | None) -> bool:
    """Whether a training session is part of the checkpoint at ``end_iteration``: it began before
    the checkpoint was written. (A session resumed at iteration k trains k again, so k alone does
    not tell; without the file, a session that began at or before the checkpoint's iteration.)"""
    if checkpoint is not None and checkpoint.is_file() and "started_at" in session:
        return session["started_at"] < checkpoint.stat().st_mtime
    return session["start_iteration"] <= end_iteration


def lineage(run_dir: Path, end_iteration: int, root_command: str | None, checkpoint: Path | None = None) -> list[dict]:
    """The training stages that led to ``end_iteration`` of ``run_dir`` (its file ``checkpoint``),
    oldest first: one per training session (a resumed run has several, each with its own command
    and commit)."""
    stages = []
    while run_dir is not None:
        config = json.loads((run_dir / "config.json").read_text())
        provenance = run_dir / "provenance.json"
        sessions = json.loads(provenance.read_text())["sessions"] if provenance.exists() else []
        sessions = [x for x in sessions if trained_it(x, end_iteration, checkpoint)]
        steps = config["env"]["num_envs"] * config["runner"]["num_steps_per_env"]
        common = {"run": run_dir.name}
        if config.get("policy") != "gait":   # π_G's env takes the frozen π_L's, recorded with it
            common["stance_feet"] = config["env"].get("stance_feet", DEFAULT_STANCE_FEET)
        run_stages = []
        if sessions:
            ends = [x["start_iteration"] for x in sessions[1:]] + [end_iteration]
            for session, end in zip(sessions, ends):
                run_stages.append({
                    **common, "start_iteration": session["start_iteration"], "end_iteration": end,
                    # A resumed session re-numbers its first iteration like the checkpoint it loaded: + 1.
                    "samples": (end - session["start_iteration"] + 1) * session_steps(session, steps),
                    "wall_time_s": round(session_wall_time(session, end, run_dir), 1),
                    "seed": session.get("seed", config["env"]["seed"]),
                    "commit": session.get("commit") or run_commit(run_dir), "command": session["command"],
                    "recipe": session.get("recipe", DEFAULT_RECIPE),
                    # `run`'s backward /cmd_vel limit, as the session trained (absent: the recipe's).
                    **({"backward_fraction": session["backward_fraction"]}
                       if session.get("backward_fraction") is not None else {}),
                })
        else:   # a run from before provenance.json: one stage, timed by its files
            saved = [i for i in checkpoint_iterations(run_dir) if i <= end_iteration]
            last = run_dir / f"model_{saved[-1]}.pt" if saved else None
            wall = last.stat().st_mtime - (run_dir / "config.json").stat().st_mtime if last else 0.0
            run_stages.append({
                **common, "start_iteration": 0, "end_iteration": end_iteration, "samples": (end_iteration + 1) * steps,
                "wall_time_s": round(wall, 1), "seed": config["env"]["seed"], "commit": run_commit(run_dir),
                "command": root_command or "unknown (the run has no provenance.json)", "recipe": DEFAULT_RECIPE,
            })
        stages += run_stages[::-1]
        first = sessions[0] if sessions else {}
        init_from = first.get("init_from")
        if init_from and is_deployment_file(Path(init_from)):
            # Started from shipped weights: their own record holds the stages before, unless a
            # policy shipped since (from this run's descendants) took that file's place: then
            # the stages before this run's first are the ones it started from.
            record = Path(init_from).with_suffix(".json")
            if not record.is_file():
                raise FileNotFoundError(f"{init_from} has no provenance record {record}")
            before = json.loads(record.read_text())["stages"]
            runs = [stage["run"] for stage in before]
            stages += (before[:runs.index(run_dir.name)] if run_dir.name in runs else before)[::-1]
            init_from = None
        run_dir = Path(init_from).parent if init_from else None
        end_iteration, checkpoint = first.get("start_iteration", 0), Path(init_from) if init_from else None
    return stages[::-1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.ship", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path, help="a training run directory (runs/locomotion_bio_...)")
    parser.add_argument("--checkpoint", type=Path, help="checkpoint to ship (default: the newest in RUN_DIR)")
    parser.add_argument("--name", help="file name in lta_policies/data (default: pi_L_bio; for a π_G run pi_G_<variant>)")
    parser.add_argument("--out-dir", type=Path, default=DATA_DIR, help="where to write (default: lta_policies/data)")
    parser.add_argument("--command", help="the training command of the first stage, when its run has no provenance.json")
    parser.add_argument("--fig3a", type=Path, metavar="DIR",
                        help="also run the Figure 3a study (all terrains) and write its CSV and table into DIR")
    parser.add_argument("--robots-per-gait", type=int, default=8, help="evaluation robots per gait (default: 8)")
    parser.add_argument("--seconds", type=float, default=10.0, help="evaluation length (default: 10 s)")
    parser.add_argument("--robots", type=int, default=16, help="π_G only: robots per evaluation terrain (default: 16)")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo threads of the evaluation (default: 2)")
    args = parser.parse_args(argv)

    config_path = args.run_dir / "config.json"
    if not config_path.is_file():
        parser.error(f"{args.run_dir} is not a training run (no config.json)")
    checkpoint = args.checkpoint or latest_checkpoint(args.run_dir)
    if args.checkpoint and not args.checkpoint.is_file():
        parser.error(f"checkpoint {args.checkpoint} not found (give its path: RUN_DIR/model_N.pt)")
    if checkpoint is None:
        parser.error(f"no checkpoint to ship in {args.run_dir}")
    config = json.loads(config_path.read_text())
    if config.get("policy") == "gait":
        return ship_gait(args, config, checkpoint)
    args.name = args.name or "pi_L_bio"
    env_cfg = config["env"]
    blob = torch.load(checkpoint, map_location="cpu", weights_only=True)
    iteration = int(blob["iter"])
    stages = lineage(args.run_dir, iteration, args.command, checkpoint)
    if stages[0]["command"].startswith("unknown") and args.command is None:
        parser.error(f"{stages[0]['run']} has no provenance.json: say how it was trained with --command")
    if (reach := saved_reach(blob)) is not None:
        stages[-1]["command_reach"] = reach   # how much of its recipe's commands it knows (`run`'s limits)

    args.out_dir.mkdir(parents=True, exist_ok=True)
    weights = args.out_dir / f"{args.name}.pt"
    export_actor(blob, weights, variant=env_cfg["variant"], stance_feet=env_cfg.get("stance_feet", DEFAULT_STANCE_FEET))
    actor = actor_from_file(weights)   # the file just written, as a user will load it
    result = evaluate(actor, env_cfg["variant"], args.robots_per_gait, args.seconds, seed=123, threads=args.threads,
                      source=weights)
    print(format_result(result))
    fig3a = None
    if args.fig3a:
        from lta_policies.fig3a import run_protocol, summary

        rows = run_protocol(actor, env_cfg["variant"], args.fig3a, seed=123, threads=args.threads)[1]
        fig3a = {"command": f"python -m lta_policies.evaluate locomotion --policy {weights.name} --protocol fig3a "
                            f"--variant {env_cfg['variant']} --seed 123", "terrains": summary(rows)}
    record = {
        "weights": weights.name,
        "variant": env_cfg["variant"],
        "run": args.run_dir.name,
        "checkpoint": checkpoint.name,
        "iteration": iteration,
        "samples": sum(stage["samples"] for stage in stages),
        "wall_time_s": round(sum(stage["wall_time_s"] for stage in stages), 1),
        "seed": env_cfg["seed"],
        "commit": stages[-1]["commit"],
        "command": stages[-1]["command"],
        "stages": stages,
        "machine": f"{env_cfg['threads']} MuJoCo threads, torch device {env_cfg['device']}",
        "evaluation_command": f"python -m lta_policies.evaluate locomotion --policy {weights.name} --protocol gaits "
                              f"--variant {env_cfg['variant']} --robots-per-gait {args.robots_per_gait} "
                              f"--seconds {args.seconds:g} --seed 123",
        "evaluation": {**result, "actor": weights.name},
        **({"fig3a": fig3a} if fig3a else {}),
    }
    (args.out_dir / f"{args.name}.json").write_text(json.dumps(record, indent=2))
    print(f"[ship] {weights} ({weights.stat().st_size / 1e6:.2f} MB) and {args.name}.json written")
    return 0


GAIT_CHECK_TERRAINS = ("flat", "h2")   # Figure 4's terrains


def ship_gait(args: argparse.Namespace, config: dict, checkpoint: Path) -> int:
    """Ship a π_G checkpoint: deployment weights, checked, and a provenance record with a short
    evaluation of the deterministic policy."""
    from lta_policies.fig3a import NOMINAL
    from lta_policies.gait_env import GaitEnvConfig, evaluate_gait_policy
    from lta_policies.gait_observation import GAIT_OBS_DIM, load_gait_policy
    from lta_policies.policy_file import file_sha256
    from lta_policies.train_gait import gait_commands, gait_reward_config, recorded_settings

    settings = recorded_settings(config["settings"])
    name = args.name or f"pi_G_{settings['variant']}"
    blob = torch.load(checkpoint, map_location="cpu", weights_only=True)
    iteration = int(blob["iter"])
    stages = lineage(args.run_dir, iteration, args.command, checkpoint)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    weights = args.out_dir / f"{name}.pt"
    export_actor(blob, weights, obs_groups=["policy"])
    actor = load_gait_policy(weights)
    locomotion_policy = Path(settings["locomotion_policy"])
    evaluation = {}
    for terrain in GAIT_CHECK_TERRAINS:
        cfg = GaitEnvConfig(num_envs=args.robots, threads=args.threads, seed=123, terrain=terrain,
                            policy_ratio=settings["policy_ratio"], locomotion_policy=str(locomotion_policy),
                            commands=gait_commands(settings),
                            randomization=NOMINAL, rewards=gait_reward_config(settings))
        evaluation[terrain] = evaluate_gait_policy(actor, cfg, args.seconds)
        print(f"[ship] {terrain}: {json.dumps(evaluation[terrain])}")
    record = {
        "weights": weights.name, "policy": "gait", "variant": settings["variant"],
        "observation_dim": GAIT_OBS_DIM, "outputs": "8 logits; the gait is their argmax",
        "run": args.run_dir.name, "checkpoint": checkpoint.name, "iteration": iteration,
        "samples": sum(stage["samples"] for stage in stages),
        "wall_time_s": round(sum(stage["wall_time_s"] for stage in stages), 1),
        "seed": config["env"]["seed"], "commit": stages[-1]["commit"], "command": stages[-1]["command"],
        "stages": stages, "settings": settings,
        "locomotion_policy": {"file": locomotion_policy.name, "sha256": file_sha256(locomotion_policy)},
        "machine": f"{config['env']['threads']} MuJoCo threads, torch device {config['env']['device']}",
        "evaluation": {"robots": args.robots, "seconds": args.seconds, "seed": 123, "randomisation": "none",
                       "terrains": evaluation},
    }
    (args.out_dir / f"{name}.json").write_text(json.dumps(record, indent=2))
    print(f"[ship] {weights} ({weights.stat().st_size / 1e6:.2f} MB) and {name}.json written")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
