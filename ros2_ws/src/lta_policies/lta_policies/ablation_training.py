"""Train the paper's π_L ablation study at equal budget: π_L^bio, π_L^noβ and π_L^noSE.

    python -m lta_policies.ablation_training [--iterations 2000] [--learning-rate-steps IT:LR,...] [--seed 1]
        [--envs 256] [--steps 24] [--threads N] [--precision fp32|bf16] [--study-dir runs/ablation_study]
        [--variants bio,no_beta,no_se] [--ship]

One recipe for the three, the paper's: ``train locomotion --recipe flat`` (flat ground, Supplementary
Table 4's commands, every reward and PPO setting at train's defaults), with the same robots, steps
per iteration, iterations and seed. The variants train one after another
(one training at a time on a small machine), each in <study-dir>/<variant>/. Run the same command
again after an interruption (Ctrl-C, a kill, a machine that went away): a finished variant is
skipped, an interrupted one resumes from its newest checkpoint (``train --resume``) for the
iterations it still lacks, a missing one starts. Ctrl-C stops the running training cleanly (it
saves) and starts no other.

Equal budget also means the same code: the study records the commit it started at in
<study-dir>/study.json and warns when it goes on at another one (each run's provenance names its own).

A finished study can be extended alike for the three: a larger --iterations, with
--learning-rate-steps for the new iterations (e.g. ``--iterations 8000 --learning-rate-steps
4000:2e-4,6000:1e-4``: Table 3's 5e-4 up to iteration 3999, then 2e-4, then 1e-4; a phase resumes
from the last checkpoint of the one before, so that iteration runs again at the new rate). The study must
first be finished at its recorded iterations, so that each stage of it runs at one commit for all
three; study.json records each extension with its commit.

With ``--ship`` the finished study is shipped into lta_policies/data as ``STUDY_FILES`` names it
(``lta_policies.ship``; the flat-only π_L^bio is its own file, apart from the default π_L), and the
evaluation command (``lta_policies.ablations``) is printed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from lta_policies import DATA_DIR
from lta_policies.observation import VARIANTS
from lta_policies.ppo_config import LEARNING_RATE
from lta_policies.train import PRECISIONS, bf16_is_fast, checkpoint_iterations, git_commit

RECIPE = "flat"
# The study's deployment files: the ablations under the names; its bio apart from the
# default π_L (pi_L_bio.pt), which trains on a terrain curriculum.
STUDY_FILES = {"bio": "pi_L_bio_flat", "no_beta": "pi_L_no_beta", "no_se": "pi_L_no_se"}
# The settings that make the budget: one study keeps them (an extension adds iterations and their
# learning rates). Threads change only speed, precision only the rounding of the update (each run's
# provenance names its own), so a study may go on elsewhere.
BUDGET = ("iterations", "seed", "envs", "steps", "learning_rate_steps")


def parse_learning_rate_steps(text: str, iterations: int) -> list[list]:
    """``"4000:2e-4,6000:1e-4"`` -> ``[[4000, 2e-4], [6000, 1e-4]]``: from iteration 4000 on, Adam's
    learning rate is 2e-4, from 6000 on 1e-4 (before the first step: Table 3's). ValueError on a bad step."""
    steps: list[list] = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        at, sep, rate = item.partition(":")
        try:
            at_iteration, value = int(at), float(rate)
        except ValueError:
            raise ValueError(f"{item!r}: expected ITERATION:RATE, e.g. 4000:2e-4") from None
        if not sep or not 0 < at_iteration < iterations:
            raise ValueError(f"{item!r}: the iteration must lie between 0 and --iterations ({iterations})")
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{item!r}: the learning rate must be a finite number > 0")
        if steps and at_iteration <= steps[-1][0]:
            raise ValueError(f"{item!r}: the steps must come in increasing order of iteration")
        steps.append([at_iteration, value])
    return steps


def phase(next_iteration: int, iterations: int, steps: list[list]) -> tuple[int, float]:
    """(end, rate): the iteration where the learning rate next changes (or the study ends), and the
    rate at ``next_iteration``."""
    rate, end = LEARNING_RATE, iterations
    for at_iteration, value in steps:
        if at_iteration > next_iteration:
            end = at_iteration
            break
        rate = value
    return end, rate


def study_run(variant_dir: Path) -> Path | None:
    """The training run of one variant of the study, None before it started; ValueError when the
    folder holds several (the study would no longer know which one is its run)."""
    runs = sorted(p for p in variant_dir.glob("locomotion_*") if p.is_dir()) if variant_dir.is_dir() else []
    if len(runs) > 1:
        raise ValueError(f"{variant_dir} holds {len(runs)} runs ({', '.join(r.name for r in runs)}); "
                         "keep the study's one and move the others away")
    return runs[0] if runs else None


def last_saved(run: Path | None) -> int | None:
    """The iteration of a run's newest checkpoint, None before its first."""
    saved = checkpoint_iterations(run) if run is not None else []
    return saved[-1] if saved else None


def finished(run: Path | None, iterations: int) -> bool:
    """``train --iterations N`` runs iterations 0 to N - 1 and saves the last."""
    last = last_saved(run)
    return last is not None and last >= iterations - 1


def next_iteration(run: Path | None) -> int:
    """The first iteration a run has not yet saved."""
    last = last_saved(run)
    return 0 if last is None else last + 1


def train_command(variant: str, args: argparse.Namespace, run: Path | None, end: int, rate: float) -> list[str]:
    """The ``train`` command that brings ``variant`` to iteration ``end`` - 1, the end of its current
    phase, at that phase's learning rate ``rate`` (both from ``phase``): a fresh run, or the
    resumption of ``run`` (a resumed run goes on at the iteration of its newest checkpoint, which it
    runs again). The recipe and settings are the study's."""
    common = ["--envs", str(args.envs), "--steps", str(args.steps), "--threads", str(args.threads),
              "--precision", args.precision, "--save-interval", str(args.save_interval),
              "--learning-rate", repr(rate)]   # repr: the rate study.json records, every digit
    base = [sys.executable, "-m", "lta_policies.train", "locomotion"]
    last = last_saved(run)
    if last is None:
        return [*base, "--variant", variant, "--recipe", RECIPE, "--seed", str(args.seed),
                "--iterations", str(end), "--runs-dir", str(args.study_dir / variant), *common]
    return [*base, "--variant", variant, "--resume", str(run), "--iterations", str(end - last), *common]


class Trainer:
    """Runs one ``train`` at a time. Ctrl-C reaches the training too (the same process group), which
    saves and exits; SIGTERM to this process is passed on to it. Either way no other one starts."""

    def __init__(self) -> None:
        self.child: subprocess.Popen | None = None
        self.stopped = False

    def on_signal(self, signum, frame) -> None:
        self.stopped = True
        if signum == signal.SIGTERM and self.child is not None and self.child.poll() is None:
            self.child.terminate()

    def run(self, command: list[str]) -> int:
        self.child = subprocess.Popen(command)
        code = self.child.wait()
        self.child = None
        return code


def write_study(path: Path, study: dict) -> None:
    """study.json, replaced whole (a crash mid-write leaves the old file, not half of the new)."""
    partial = path.with_suffix(".json.partial")
    partial.write_text(json.dumps(study, indent=2) + "\n")
    os.replace(partial, path)


def extends(recorded: dict, settings: dict) -> bool:
    """Whether ``settings`` carry the recorded study on: more iterations, the same seed, robots and
    steps, and the same learning rates over the iterations already recorded."""
    done = recorded["iterations"]
    same = all(recorded[k] == settings[k] for k in BUDGET if k not in ("iterations", "learning_rate_steps"))
    return (same and settings["iterations"] > done
            and [s for s in settings["learning_rate_steps"] if s[0] < done] == recorded["learning_rate_steps"])


def record_study(study_dir: Path, args: argparse.Namespace) -> None:
    """Write the study's commit and settings at its start, or an extension of a finished study;
    warn when it goes on at a commit other than its stage's."""
    path = study_dir / "study.json"
    commit = git_commit()
    settings = {k: getattr(args, k) for k in BUDGET}
    if not path.is_file():
        study_dir.mkdir(parents=True, exist_ok=True)
        write_study(path, {"commit": commit, "recipe": RECIPE, "settings": settings})
        return
    try:
        study = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not JSON ({error})") from None
    settings_recorded = study.get("settings") if isinstance(study, dict) else None
    if not isinstance(settings_recorded, dict):
        settings_recorded = {}
    recorded = {"learning_rate_steps": [], **settings_recorded}   # studies before steps had none
    if set(recorded) != set(BUDGET) or "commit" not in study:
        raise ValueError(f"{path} is not a study record (its settings should name {', '.join(BUDGET)}, "
                         "and the study its commit)")
    if recorded != settings:
        if not extends(recorded, settings):
            raise ValueError(f"{path} records {recorded}; this command asks {settings}. Go on with the study's "
                             "settings, extend it (more --iterations, --learning-rate-steps only beyond its "
                             "iterations), or start another --study-dir")
        unfinished = [v for v in VARIANTS if not finished(study_run(study_dir / v), recorded["iterations"])]
        if unfinished:
            raise ValueError(f"{path}: finish {', '.join(unfinished)} at the study's {recorded['iterations']} "
                             f"iterations (this command with --iterations {recorded['iterations']} and the study's "
                             f"learning-rate steps) before extending it to {settings['iterations']}, so that each "
                             "stage runs at one commit for all three")
        study["settings"] = settings
        study["extensions"] = [*study.get("extensions", []),
                               {"from_iterations": recorded["iterations"], "commit": commit, "settings": settings}]
        write_study(path, study)
        print(f"[ablation_training] extending the study from {recorded['iterations']} to {settings['iterations']} "
              f"iterations at commit {commit}", flush=True)
        return
    stage_commit = study["extensions"][-1]["commit"] if study.get("extensions") else study["commit"]
    if stage_commit != commit:
        print(f"[ablation_training] warning: this stage of the study started at commit {stage_commit}, this is "
              f"{commit}; equal budget wants one commit for the three", flush=True)


def ship(study_dir: Path, variants: list[str]) -> int:
    from lta_policies.ablations import FLAGS   # its evaluation's command line; heavy, needed only here

    for variant in variants:
        run = study_run(study_dir / variant)
        code = subprocess.run([sys.executable, "-m", "lta_policies.ship", str(run),
                               "--name", STUDY_FILES[variant]]).returncode
        if code != 0:
            return code
    flags = " ".join(f"{FLAGS[v]} {DATA_DIR / STUDY_FILES[v]}.pt" for v in VARIANTS)
    print(f"[ablation_training] evaluate: python -m lta_policies.ablations {flags} --out docs/results", flush=True)
    return 0


def train_all(trainer: Trainer, variants: list[str], args: argparse.Namespace) -> int:
    for variant in variants:
        run = study_run(args.study_dir / variant)
        if run is not None and last_saved(run) is None:
            # Stopped before its first checkpoint: nothing to resume, and a second run would make
            # the study's folder ambiguous.
            print(f"[ablation_training] {variant}: {run} has no checkpoint; removing it to start afresh", flush=True)
            shutil.rmtree(run)
            run = None
        if finished(run, args.iterations):
            print(f"[ablation_training] {variant}: done ({run}, iteration {last_saved(run)})", flush=True)
            continue
        start = "starting" if last_saved(run) is None else f"resuming {run} at iteration {last_saved(run)}"
        print(f"[ablation_training] {variant}: {start}; {args.iterations} iterations in all", flush=True)
        while not finished(run, args.iterations):
            if trainer.stopped:   # a Ctrl-C between two phases
                return 1
            end, rate = phase(next_iteration(run), args.iterations, args.learning_rate_steps)
            print(f"[ablation_training] {variant}: to iteration {end - 1} at learning rate {rate:g}", flush=True)
            code = trainer.run(train_command(variant, args, run, end, rate))
            run = study_run(args.study_dir / variant)
            if code != 0 or trainer.stopped or last_saved(run) != end - 1:
                print(f"[ablation_training] {variant} stopped at iteration {last_saved(run)} of {args.iterations - 1} "
                      f"(exit code {code}); run the same command to go on", file=sys.stderr, flush=True)
                return code or 1
    print("[ablation_training] trained: " + ", ".join(f"{v} {study_run(args.study_dir / v)}" for v in variants),
          flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.ablation_training", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=2000,
                        help="PPO iterations per variant (default: 2000, 12.3 M samples at 256 x 24)")
    parser.add_argument("--learning-rate-steps", default="", metavar="IT:LR,...",
                        help="Adam's learning rate from iteration IT on, e.g. 4000:2e-4,6000:1e-4 (default: none, "
                             f"Table 3's {LEARNING_RATE:g} throughout); to extend a finished study, only beyond "
                             "its iterations")
    parser.add_argument("--seed", type=int, default=1, help="the seed of every variant (default: 1)")
    parser.add_argument("--envs", type=int, default=256, help="parallel robots (default: 256)")
    parser.add_argument("--steps", type=int, default=24, help="control steps per robot per iteration (default: 24)")
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1,
                        help="MuJoCo and torch threads (default: all cores)")
    parser.add_argument("--precision", choices=PRECISIONS, default=None,
                        help="the PPO update's precision (default: bf16 where the CPU has bfloat16 "
                             "hardware, else fp32, the faster here; train --help)")
    parser.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations (default: 50)")
    parser.add_argument("--study-dir", type=Path, default=Path("runs/ablation_study"),
                        help="where the three runs go (default: runs/ablation_study)")
    parser.add_argument("--variants", default=",".join(VARIANTS),
                        help=f"comma-separated, in this order (default: {','.join(VARIANTS)})")
    parser.add_argument("--ship", action="store_true",
                        help="once all are trained, ship them into lta_policies/data (STUDY_FILES)")
    args = parser.parse_args(argv)
    if args.precision is None:
        args.precision = "bf16" if bf16_is_fast("cpu") else "fp32"
    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    if not variants or set(variants) - set(VARIANTS) or len(set(variants)) < len(variants):
        parser.error(f"--variants: each of {', '.join(VARIANTS)} at most once")
    for name in ("iterations", "envs", "steps", "threads", "save_interval"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1")
    try:
        args.learning_rate_steps = parse_learning_rate_steps(args.learning_rate_steps, args.iterations)
    except ValueError as error:
        parser.error(f"--learning-rate-steps {error}")
    try:
        record_study(args.study_dir, args)
        for variant in variants:   # one run per variant, checked before any training starts
            study_run(args.study_dir / variant)
    except ValueError as error:
        print(f"[ablation_training] error: {error}", file=sys.stderr)
        return 2

    trainer = Trainer()
    previous = {sig: signal.signal(sig, trainer.on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = train_all(trainer, variants, args)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return ship(args.study_dir, variants) if code == 0 and args.ship else code


if __name__ == "__main__":
    raise SystemExit(main())
