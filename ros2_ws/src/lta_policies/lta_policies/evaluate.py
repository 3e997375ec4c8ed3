"""Evaluate a trained π_L, or π_G, in the training env (batched, estimator in the loop, no ROS).

    python -m lta_policies.evaluate locomotion --policy PATH
        [--protocol fig3a|fig3b|gaits|fig4|sideways|turns|stops|fig3c|scripts] [--variant V] [--out DIR]
        [--seed S] [--threads N] [--terrains T1,T2] [--script FILE ...] [--runs N]
    python -m lta_policies.evaluate gait --protocol fig4|fig5 [--policy [NAME=]PI_G.pt ...] ...
        (π_G: the paper's Figures 4 and 5, lta_policies.evaluate_gait; its options:
        ``python -m lta_policies.evaluate gait --help``)

``fig3a`` (default): the paper's Figure 3a study (lta_policies.fig3a): a CSV with the authors'
columns and a markdown table side by side with the paper's numbers, plus a per-gait table.

``fig3b``: the paper's Figure 3b study (lta_policies.fig3b): a sinusoidal v_x and ω_z (ours:
the authors' data is lost) while the commanded gait switches every 2 s through the moving gaits,
5 robots on flat (h0) and on h3: falls, cmd_err and contact error per terrain (markdown, JSON),
the per-tick series (CSV) and their plot, transitions shaded, falls marked.

``gaits``: each robot holds one gait for the whole run under Table 4 commands (the stand gait
with a zero command). Per gait it prints: contact-schedule match (actual contacts vs the BGS reference, %),
mean velocity error ||v - v_cmd|| over (v_x, v_y, ω_z), forward-velocity error, and falls per
robot-minute; and the estimator's accuracy on these walking robots (velocity RMSE, height RMSE,
tilt error, contact accuracy), the figures the estimator issue asks to re-run with a policy.

``fig4``, ``sideways``, ``turns``, ``stops``, ``fig3c``: command profiles replayed
(lta_policies.profiles): the paper's Figure 4 command with each gait held and with the froude
rule on flat and h2; trot sideways at ±0.2 and ±0.4 m/s; trot and run turning at ±0.8 rad/s (the
outward slip); stops from 1.0, 1.5 and 2.5 m/s; Figure 3c's trot over 0.05 m
bars. Each prints a markdown table (written to --out too, with a JSON; fig3c also a plot).

``scripts``: command scripts in the ROS stack's format (default: its demo and its profiles:
sinusoidal speed and yaw, lateral steps, spins, a ramp to 2.5 m/s), one robot each, on h0-h3,
--runs times with the seeds from --seed on (each its own terrain map): falls, judged from the
simulator truth until each script's end, and cmd_err, per script and terrain.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NAMES, NUM_GAITS
from lta_policies import fig3b
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.fig3a import DEPLOYED_STATE, TERRAINS as FIG3A_TERRAINS
from lta_policies.observation import VARIANTS, observation_dim
from lta_policies.metrics import contact_error, velocity_error
from lta_policies.policy_file import checkpoint_stance_feet, policy_variant, recorded_variant, variant_of_inputs
from lta_policies.ppo_config import actor_from_export, export_actor
from lta_policies.profiles import PAPER_DATA, SCRIPT_SEEDS

WARMUP_S = 1.0  # skip the first second after a (re)start: the gait is still being entered


def read_actor(path: Path) -> tuple[torch.nn.Module, bool]:
    """The actor of deployment weights (actor.pt) or of a training checkpoint (model_<it>.pt), and
    whether ``path`` was a checkpoint; the file is read once."""
    blob = torch.load(path, map_location="cpu", weights_only=True)
    if isinstance(blob, dict) and "actor_state_dict" in blob:
        return export_actor(blob, None, stance_feet=checkpoint_stance_feet(path)), True
    return actor_from_export(blob, path), False


def actor_from_file(path: Path) -> torch.nn.Module:
    """Deployment weights (actor.pt), or the actor of a training checkpoint (model_<it>.pt)."""
    return read_actor(path)[0]


def load_for_evaluation(path: Path, given: str | None) -> tuple[torch.nn.Module, str]:
    """The actor of ``path`` and the π_L variant to evaluate it as: ``given`` (--variant), else what
    the file or its records say (``policy_file.policy_variant``; a checkpoint: its run's
    config.json). ValueError in one line when the file does not take that variant's inputs."""
    actor, checkpoint = read_actor(path)
    if given is None:
        if checkpoint:
            found = recorded_variant(path)
            given = found[0] if found is not None else variant_of_inputs(path, actor.obs_dim).variant
        else:
            given = policy_variant(path).variant
    if given not in VARIANTS:
        raise ValueError(f"{path}: recorded variant {given!r} is not a π_L variant; valid: {', '.join(VARIANTS)}")
    if observation_dim(given) != actor.obs_dim:
        raise ValueError(f"{path} takes {actor.obs_dim} inputs; variant '{given}' gives {observation_dim(given)}")
    return actor, given


def evaluate(actor: torch.nn.Module, variant: str, robots_per_gait: int, seconds: float, seed: int,
             threads: int, *, source: Path) -> dict:
    """The gaits protocol of ``actor``, loaded from ``source`` (recorded in the result)."""
    n = robots_per_gait * NUM_GAITS
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=n, variant=variant, threads=threads, seed=seed,
                                            episode_seconds=seconds + 1.0, stance_feet=actor.stance_feet,
                                            held_gaits=tuple(range(NUM_GAITS)), state_source=DEPLOYED_STATE))
    gait = np.arange(n) % NUM_GAITS
    sums = {k: np.zeros(n) for k in ("contact_match", "vel_err", "vx_err", "ticks", "falls",
                                     "est_v_sq", "est_z_sq", "est_tilt", "est_contact", "est_z_ticks")}
    obs = env.get_observations()
    steps = int(round(seconds / env.dt))
    with torch.inference_mode():
        for _ in range(steps):
            obs, _, done, extras = env.step(actor(obs["policy"]))
            step = env.last_step
            truth, state, ref = step.truth, step.state, step.reference
            live = step.time >= WARMUP_S
            fell = done.numpy() & ~extras["time_outs"].numpy()
            sums["falls"] += fell
            live &= ~fell
            sums["ticks"] += live
            sums["contact_match"] += live * (1 - contact_error(truth.foot_contact, ref.contact_ref))
            sums["vel_err"] += live * velocity_error(truth.base_linear_velocity_body,
                                                     truth.base_angular_velocity[:, 2], step.v_cmd)
            sums["vx_err"] += live * np.abs(truth.base_linear_velocity_body[:, 0] - step.v_cmd[:, 0])
            sums["est_v_sq"] += live * np.square(state.v_body - truth.base_linear_velocity_body).sum(-1)
            on_ground = live & truth.foot_contact.any(axis=1)
            sums["est_z_sq"] += on_ground * np.square(state.base_height - truth.base_height)
            sums["est_z_ticks"] += on_ground
            cos_tilt = np.clip((state.gravity_body * truth.gravity_body).sum(-1), -1.0, 1.0)
            sums["est_tilt"] += live * np.degrees(np.arccos(cos_tilt))
            sums["est_contact"] += live * (state.contact == truth.foot_contact).mean(-1)
    env.close()

    def per_gait(key: str, g: int, denominator: str = "ticks") -> float:
        mask = gait == g
        return float(sums[key][mask].sum() / max(sums[denominator][mask].sum(), 1))

    minutes = robots_per_gait * seconds / 60.0
    result = {"actor": str(source), "variant": variant, "seconds": seconds, "seed": seed,
              "robots_per_gait": robots_per_gait, "gaits": {}}
    for g in range(NUM_GAITS):
        result["gaits"][NAMES[g]] = {
            "contact_match_pct": 100 * per_gait("contact_match", g),
            "velocity_error": per_gait("vel_err", g),
            "vx_error": per_gait("vx_err", g),
            "falls_per_robot_minute": float(sums["falls"][gait == g].sum() / minutes),
        }
    ticks = max(sums["ticks"].sum(), 1)
    result["estimator"] = {
        "velocity_rmse": float(np.sqrt(sums["est_v_sq"].sum() / ticks)),
        "height_rmse": float(np.sqrt(sums["est_z_sq"].sum() / max(sums["est_z_ticks"].sum(), 1))),
        "tilt_error_deg": float(sums["est_tilt"].sum() / ticks),
        "contact_accuracy_pct": float(100 * sums["est_contact"].sum() / ticks),
    }
    return result


def format_result(result: dict) -> str:
    lines = [f"{'gait':<7} {'contact match':>13} {'|v - v_cmd|':>12} {'|vx err|':>9} {'falls/robot-min':>16}"]
    for name, r in result["gaits"].items():
        lines.append(f"{name:<7} {r['contact_match_pct']:12.1f}% {r['velocity_error']:12.3f} "
                     f"{r['vx_error']:9.3f} {r['falls_per_robot_minute']:16.2f}")
    e = result["estimator"]
    lines.append(f"estimator on these robots: velocity RMSE {e['velocity_rmse']:.3f} m/s, height RMSE "
                 f"{e['height_rmse']:.3f} m, tilt {e['tilt_error_deg']:.2f} deg, contact accuracy "
                 f"{e['contact_accuracy_pct']:.1f} %")
    return "\n".join(lines)


def script_paths(given: list[Path] | None) -> list[Path]:
    """The scripts to replay, each checked to load; ValueError in one line for a bad one."""
    from lta_policies.commands import load_script
    from lta_policies.profiles import bringup_scripts

    paths = given or bringup_scripts()
    for path in paths:
        load_script(path)
    if len({path.stem for path in paths}) < len(paths):
        raise ValueError("--script: two scripts share a name; the table names each by its file's stem")
    return paths


def run_profile(args, actor: torch.nn.Module, terrains: tuple[str, ...]) -> int:
    """The replayed command profiles of ``actor`` (--policy): print the table, write it and its JSON
    to --out. ``terrains``: fig3b's and scripts' (the other profiles have their own)."""
    from lta_policies import profiles

    args.out.mkdir(parents=True, exist_ok=True)
    name = f"{args.protocol}_{args.variant}"
    if args.protocol == "fig4":
        result = profiles.fig4(actor, args.variant, args.seed, args.threads, paper_data=args.paper_data)
        text = profiles.format_fig4(result)
    elif args.protocol == "fig3b":
        result = fig3b.run(actor, args.variant, args.seed, args.threads, args.out, name, terrains)
        text = fig3b.format_table(result) + f"\nplot: {args.out / name}.png, series: {args.out / name}.csv\n"
    elif args.protocol == "scripts":
        seeds = tuple(range(args.seed, args.seed + args.runs))
        result = profiles.scripts(actor, args.variant, args.script, seeds, args.threads, terrains)
        text = profiles.format_scripts(result)
    elif args.protocol == "fig3c":
        png = args.out / f"{name}.png"
        result = profiles.fig3c(actor, args.variant, args.seed, args.threads, png, paper_data=args.paper_data)
        text = f"### Figure 3c\n\n{json.dumps(result, indent=2)}\n\nplot: {png}\n"
    else:
        side = profiles.sideways(actor, args.variant, args.seed, args.threads) if args.protocol == "sideways" else {}
        stop = profiles.stops(actor, args.variant, args.seed, args.threads) if args.protocol == "stops" else {}
        turn = profiles.turns(actor, args.variant, args.seed, args.threads) if args.protocol == "turns" else {}
        result = {"sideways": side, "stops": stop, "turns": turn}
        text = profiles.format_profiles(side, stop, turn)
    print(text)
    (args.out / f"{name}.md").write_text(text)
    (args.out / f"{name}.json").write_text(json.dumps({"policy": str(args.policy), "seed": args.seed, **result},
                                                      indent=2))
    print(f"[evaluate] wrote {args.out}/{name}.md and .json")
    return 0


def main(argv: list[str] | None = None) -> int:
    given = sys.argv[1:] if argv is None else list(argv)
    if given[:1] == ["gait"]:   # π_G has its own options (lta_policies.evaluate_gait)
        from lta_policies.evaluate_gait import main as evaluate_gait

        return evaluate_gait(given[1:])
    parser = argparse.ArgumentParser(prog="python -m lta_policies.evaluate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("policy_kind", choices=["locomotion", "gait"], metavar="{locomotion,gait}",
                        help="which policy: locomotion = π_L; gait = π_G (its own options: evaluate gait --help)")
    parser.add_argument("--policy", type=Path, required=True,
                        help="deployment weights (e.g. lta_policies/data/pi_L_bio.pt) or a model_<it>.pt checkpoint")
    parser.add_argument("--protocol", choices=["fig3a", "fig3b", "gaits", "fig4", "sideways", "turns", "stops", "fig3c", "scripts"],
                        default="fig3a", help="default: fig3a")
    parser.add_argument("--out", type=Path, default=Path("runs/eval"),
                        help="where the tables (CSV, markdown, JSON) and plots go (default: runs/eval)")
    parser.add_argument("--paper-data", type=Path, default=PAPER_DATA,
                        help=f"the authors' figure data, for fig4 and fig3c (default: {PAPER_DATA})")
    parser.add_argument("--variant", choices=VARIANTS,
                        help="the variant it was trained as (default: what the file or its records say, as "
                             "run sim --policy reads it)")
    parser.add_argument("--robots-per-gait", type=int, default=8, help="gaits: robots holding each gait (default: 8)")
    parser.add_argument("--seconds", type=float, default=10.0, help="gaits: simulated seconds (default: 10)")
    parser.add_argument("--seed", type=int, default=123, help="seed of commands and noise (default: 123)")
    parser.add_argument("--threads", type=int, default=2, help="MuJoCo threads (default: 2)")
    parser.add_argument("--json", type=Path, help="gaits: also write the figures to this JSON file")
    parser.add_argument("--terrains", help="fig3a, fig3b, scripts: the terrains to run, comma-separated (default: "
                        f"fig3a and scripts {','.join(FIG3A_TERRAINS)}, fig3b {','.join(fig3b.TERRAINS)})")
    parser.add_argument("--script", type=Path, action="append", metavar="FILE",
                        help="scripts: a command script to replay (repeatable; default: the ROS stack's demo and "
                             "lta_bringup/data/profiles/*.yaml)")
    parser.add_argument("--runs", type=int, default=len(SCRIPT_SEEDS),
                        help=f"scripts: runs of each script per terrain, seeds SEED, SEED + 1, ... (default: "
                             f"{len(SCRIPT_SEEDS)})")
    args = parser.parse_args(argv)
    if args.policy_kind == "gait":
        parser.error("π_G's options follow the word gait: python -m lta_policies.evaluate gait [options]")
    if not args.policy.is_file():
        parser.error(f"no such file: {args.policy}")
    try:
        actor, args.variant = load_for_evaluation(args.policy, args.variant)
    except ValueError as error:
        parser.error(str(error))
    default_terrains = fig3b.TERRAINS if args.protocol == "fig3b" else FIG3A_TERRAINS
    names = (default_terrains if args.terrains is None
             else tuple(t.strip() for t in args.terrains.split(",") if t.strip()))
    unknown = [t for t in names if t not in FIG3A_TERRAINS]
    if unknown or not names:
        parser.error(f"--terrains: unknown {', '.join(unknown) or '(none given)'}; valid: {', '.join(FIG3A_TERRAINS)}")
    if args.protocol == "fig3a":
        from lta_policies.fig3a import run_protocol

        terrains = tuple(FIG3A_TERRAINS.index(t) for t in names)
        print(run_protocol(actor, args.variant, args.out, args.seed, args.threads, terrains)[0])
        print(f"[evaluate] wrote {args.out}/fig3a_{args.variant}.csv and .md")
        return 0
    if args.runs < 1:
        parser.error(f"--runs must be >= 1, got {args.runs}")
    if args.protocol == "scripts":
        try:
            args.script = script_paths(args.script)
        except (ValueError, FileNotFoundError) as error:
            parser.error(str(error))
    if args.protocol in ("fig3b", "fig4", "sideways", "turns", "stops", "fig3c", "scripts"):
        return run_profile(args, actor, names)
    result = evaluate(actor, args.variant, args.robots_per_gait, args.seconds, args.seed, args.threads,
                      source=args.policy)
    print(format_result(result))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
