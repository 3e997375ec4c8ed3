"""The paper's Figure 3a locomotion study, batched in the training env (no ROS).

Commands v_x in {0, .25, .5, .75, 1} m/s x yaw rate in {-.8, -.4, 0, .4, .8} rad/s, on terrains
h0..h3, 5 repeats each (500 trials); within a trial the commanded gait steps through the seven
moving gaits every 1 s, each repeat starting from another gait. Sensor noise of Table 4 is on; the
robot is nominal (no randomisation). Every variant runs on the state estimator, as on the robot:
π_L^noSE too, which trained on simulator truth (``DEPLOYED_STATE``). A trial fails when the robot
falls. Per trial the CSV has the columns of the authors' data_fig3_fig3a_pi_bio.csv: mean absolute
error of each velocity component, cmd_err = x + y + yaw errors, cont_err in %, terr_freq (0..3),
failed. The orientation error ω_B^err of the paper's text ("base stability (magnitude of
undesirable base angular velocities)", ω_B = [ω_x, ω_y] the roll and pitch rates of r_stab) is not
a column of its own: it is roll_vel_err + pitch_vel_err (``trial_orientation_err``), commanded 0,
in both files.
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NAMES, STAND
from lta_policies.commands import GaitCycleCommands
from lta_estimator.estimator import ESTIMATOR
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig, RandomizationConfig
from lta_policies.metrics import contact_error

VX = (0.0, 0.25, 0.5, 0.75, 1.0)
YAW = (-0.8, -0.4, 0.0, 0.4, 0.8)
TERRAINS = ("flat", "h1", "h2", "h3")  # terr_freq 0..3 in the authors' files
REPEATS = 5
GAIT_PERIOD_S = 1.0
MOVING_GAITS = tuple(g for g in range(len(NAMES)) if g != STAND)
WARMUP_S = 1.0
TRIAL_S = WARMUP_S + GAIT_PERIOD_S * len(MOVING_GAITS)
COLUMNS = ("vel_cmd_x", "vel_cmd_y", "vel_cmd_yaw", "x_vel_err", "y_vel_err", "z_vel_err", "roll_vel_err",
           "pitch_vel_err", "yaw_vel_err", "cmd_err", "cont_err", "terr_freq", "failed")
# The paper's π_L^bio (shared/paper_data/README.md, from the authors' data_fig3_fig3a_pi_bio.csv):
# falls of 125, mean cmd_err of the trials that did not fail, mean cont_err [%], per terrain.
PAPER = {"falls": (0, 0, 0, 0), "cmd_err": (0.140, 0.155, 0.168, 0.185), "cont_err": (8.9, 10.7, 12.8, 16.4)}
NOMINAL = RandomizationConfig(friction_std=0.0, trunk_mass_std=0.0, gain_std=0.0, init_q_range=0.0)
# Evaluation runs π_L as deployed: on the estimator's s, whatever it trained on (the paper's noSE
# fails from "the accumulation of error within the SE", Results).
DEPLOYED_STATE = ESTIMATOR


def orientation_err(base_rate: np.ndarray) -> np.ndarray:
    """ω_B^err of a tick: |ω_x| + |ω_y| [rad/s] from the roll and pitch rates (..., 2), commanded 0.
    Its mean over a trial's ticks is the trial's roll_vel_err + pitch_vel_err."""
    return np.abs(np.asarray(base_rate)).sum(axis=-1)


def trial_orientation_err(row: dict) -> float:
    """A trial's ω_B^err from its CSV row (ours or the authors'): mean |ω_x| + mean |ω_y| [rad/s]."""
    return float(row["roll_vel_err"]) + float(row["pitch_vel_err"])


def run_terrain(actor, variant: str, terrain_index: int, seed: int, threads: int,
                grid=(VX, YAW, REPEATS), trial_s: float = TRIAL_S,
                state_source: str = DEPLOYED_STATE) -> tuple[list[dict], dict]:
    """All trials of one terrain at once; returns the CSV rows and per-gait sums. ``trial_s``:
    the length of a trial, warm-up included (shorter in tests); ``state_source``: what π_L observes
    as s (``LocomotionEnvConfig.state_source``)."""
    vxs, yaws, repeats = grid
    trials = list(itertools.product(vxs, yaws, range(repeats)))
    n = len(trials)
    v_cmd = np.array([[vx, 0.0, yaw] for vx, yaw, _ in trials])
    offsets = np.array([repeat for _, _, repeat in trials])
    commands = GaitCycleCommands(v_cmd, MOVING_GAITS, GAIT_PERIOD_S, offsets)
    cfg = LocomotionEnvConfig(num_envs=n, variant=variant, threads=threads, seed=seed + terrain_index,
                              episode_seconds=trial_s + 10.0, terrain=TERRAINS[terrain_index],
                              randomization=NOMINAL, stance_feet=actor.stance_feet,
                              state_source=state_source)
    env = LocomotionEnv(cfg, commands=commands)
    abs_err = np.zeros((n, 6))
    contact_mismatch = np.zeros(n)
    ticks = np.zeros(n)
    failed = np.zeros(n, dtype=bool)
    per_gait = {g: {"contact": 0.0, "velocity": 0.0, "ticks": 0, "falls": 0} for g in MOVING_GAITS}
    obs = env.get_observations()
    with torch.inference_mode():
        for _ in range(int(round(trial_s / env.dt))):
            obs, _, _, _ = env.step(actor(obs["policy"]))
            step = env.last_step   # the tick as it ended: a fallen robot before its reset
            fell = step.fallen & ~failed
            failed |= fell
            for g in MOVING_GAITS:
                per_gait[g]["falls"] += int((fell & (step.gait == g)).sum())
            live = (step.time >= WARMUP_S) & ~failed
            truth = step.truth
            actual = np.concatenate([truth.base_linear_velocity_body, truth.base_angular_velocity], axis=1)
            target = np.zeros((n, 6))
            target[:, 0], target[:, 5] = v_cmd[:, 0], v_cmd[:, 2]
            err = np.abs(actual - target)
            mismatch = contact_error(truth.foot_contact, step.reference.contact_ref)
            abs_err += live[:, None] * err
            contact_mismatch += live * mismatch
            ticks += live
            for g in MOVING_GAITS:
                mask = live & (step.gait == g)
                per_gait[g]["contact"] += mismatch[mask].sum()
                per_gait[g]["velocity"] += (err[mask][:, [0, 1, 5]]).sum(axis=1).sum()
                per_gait[g]["ticks"] += int(mask.sum())
    env.close()
    mean_err = abs_err / np.maximum(ticks, 1)[:, None]
    rows = []
    for i, (vx, yaw, _) in enumerate(trials):
        e = mean_err[i]
        rows.append(dict(zip(COLUMNS, (vx, 0.0, yaw, *e, e[0] + e[1] + e[5],
                                       100 * contact_mismatch[i] / max(ticks[i], 1),
                                       float(terrain_index), int(failed[i])))))
    return rows, per_gait


def run_protocol(actor, variant: str, out_dir: Path, seed: int = 0, threads: int = 2,
                 terrains: tuple[int, ...] = (0, 1, 2, 3), grid=(VX, YAW, REPEATS),
                 trial_s: float = TRIAL_S, state_source: str = DEPLOYED_STATE,
                 name: str | None = None) -> tuple[str, list[dict]]:
    """Run the study, write fig3a_<name>.csv and .md into ``out_dir`` (name: the variant's by
    default); returns the markdown and the rows."""
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, gait_tables = [], {}
    for k in terrains:
        terrain_rows, gait_tables[k] = run_terrain(actor, variant, k, seed, threads, grid, trial_s, state_source)
        rows += terrain_rows
        print(f"[fig3a] {TERRAINS[k]}: {sum(r['failed'] for r in terrain_rows)} of {len(terrain_rows)} failed",
              flush=True)
    with open(out_dir / f"fig3a_{name or variant}.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    markdown = format_tables(rows, gait_tables, variant)
    (out_dir / f"fig3a_{name or variant}.md").write_text(markdown)
    return markdown, rows


def summary(rows: list[dict]) -> dict[str, dict]:
    """Per terrain: falls of the trials, and mean cmd_err, contact error [%] and orientation error
    (``trial_orientation_err``) of those that did not fail (failed rows hold placeholder errors)."""
    out = {}
    for k in sorted({int(r["terr_freq"]) for r in rows}):
        mine = [r for r in rows if int(r["terr_freq"]) == k]
        ok = [r for r in mine if not r["failed"]]
        out[TERRAINS[k]] = {
            "falls": sum(r["failed"] for r in mine), "trials": len(mine),
            "cmd_err": float(np.mean([r["cmd_err"] for r in ok])) if ok else float("nan"),
            "contact_error_pct": float(np.mean([r["cont_err"] for r in ok])) if ok else float("nan"),
            "orientation_err": float(np.mean([trial_orientation_err(r) for r in ok])) if ok else float("nan"),
            "paper": {"falls": PAPER["falls"][k], "cmd_err": PAPER["cmd_err"][k], "contact_error_pct": PAPER["cont_err"][k]},
        }
    return out


def format_tables(rows: list[dict], gait_tables: dict, variant: str) -> str:
    # The paper column is bio's; the authors' own file of each ablation is ablations.py's to compare.
    heading = f"### Figure 3a protocol, π_L {variant} (ours) vs the paper's π_L^bio"
    if variant != "bio":
        heading += (f" (not the paper's π_L {variant}: `python -m lta_policies.ablations` sets each ablation "
                    "beside the authors' own file for it)")
    lines = [heading, "",
             "| terrain | falls (ours / paper) | mean cmd_err (ours / paper) | mean contact error % (ours / paper) |",
             "|---|---|---|---|"]
    for name, t in summary(rows).items():
        paper = t["paper"]
        lines.append(f"| {name} | {t['falls']} of {t['trials']} / {paper['falls']} | "
                     f"{t['cmd_err']:.3f} / {paper['cmd_err']:.3f} | "
                     f"{t['contact_error_pct']:.1f} / {paper['contact_error_pct']:.1f} |")
    lines += ["", "Per commanded gait (contact and velocity error over the trials that did not fail, "
              "velocity error = |x| + |y| + |yaw| errors; falls: trials that fell while this gait was commanded):", "",
              "| gait | " + " | ".join(f"{TERRAINS[k]} contact % / vel err / falls" for k in sorted(gait_tables)) + " |",
              "|---|" + "---|" * len(gait_tables)]
    for g in MOVING_GAITS:
        cells = []
        for k in sorted(gait_tables):
            t = gait_tables[k][g]
            n = max(t["ticks"], 1)
            cells.append(f"{100 * t['contact'] / n:.1f} / {t['velocity'] / n:.3f} / {t['falls']}")
        lines.append(f"| {NAMES[g]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
