"""Command profiles replayed in the batched training env (no ROS): Figure 4, sideways, stops, Figure 3c.

- ``fig4``: the velocity command of the authors' data_fig4_gs_unified_flat.csv (25 s, v_x up to
  2.5 m/s, ω_z ±0.95 rad/s, steps to zero; shipped as the command script data/fig4_command.csv,
  which the ROS stack plays too), one robot per gait held and one with the froude rule,
  on flat ground and on h2. Per robot: CoT, τ_%, W_ext, contact error, cmd_err (|x| + |y| + |yaw|
  mean errors, as in the authors' files) and falls, beside the authors' π_G and trot held.
- ``sideways``: trot at v_y = ±0.2 and ±0.4 m/s, on flat ground and h1: the mean |v_y - v_y_cmd|
  after the first 2 s, and falls.
- ``turns``: trot at 1.0 m/s and run at 1.8 m/s, each turning at ω_z = ±0.8 rad/s, on flat ground
  and h1: the mean outward slip |v_y| after the first second (Figure 4's largest gap to the
  authors' π_G is this y error), the x and yaw errors, and falls.
- ``stops``: the froude rule ramps to 1.0, 1.5 or 2.5 m/s, holds, and the command steps to zero:
  falls, and the time until the robot stands still.
- ``fig3c``: trot at 0.5 m/s over the 0.05 m bars (``steps`` terrain); base height, orientation
  error and foot heights against the authors' data_fig3_fig3c_pi_bio.csv.
- ``scripts``: command scripts in the ROS stack's format (by default its demo and the profiles in
  lta_bringup/data/profiles), one robot each, the froude rule where a script says ``auto``, on
  h0-h3 with several terrain seeds: falls and cmd_err per script and terrain. A pre-check in the
  batched env of what the stack is judged on (the env and the stack agree tick for tick).

Sensor noise is on, the robot is nominal (no randomisation), as in the Figure 3a protocol. The
authors' figures come from their files in ``paper_data`` (default: shared/paper_data beside the
repository); without them our figures stand alone.
"""

from __future__ import annotations

import csv
import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import NAMES, RUN, STAND, TROT
from lta_policies import DATA_DIR
from lta_policies.commands import AUTO, Step, froude_gaits, load_script, step_at
from lta_policies.env import LocomotionEnv, LocomotionEnvConfig
from lta_policies.fig3a import DEPLOYED_STATE, MOVING_GAITS, NOMINAL, TERRAINS
from lta_policies.metrics import TickMetrics, axis_errors
from lta_core import constants as C

PAPER_DATA = Path(__file__).resolve().parents[4].parent / "shared" / "paper_data"
FIG4_COMMAND = DATA_DIR / "fig4_command.csv"
FIG4_FILES = {"pi_G, flat": "data_fig4_gs_unified_flat.csv", "trot held, flat": "data_fig4_trot_flat.csv",
              "pi_G, rough": "data_fig4_gs_unified_terr.csv"}
FIG4_TERRAINS = ("flat", "h2")
SIDEWAYS_VY = (0.4, -0.4, 0.2, -0.2)
SIDEWAYS_TERRAINS = ("flat", "h1")
SIDEWAYS_SETTLE_S = 2.0       # the first seconds of a sideways run are the robot getting there
SIDEWAYS_SECONDS = 8.0
# (gait, v_x [m/s], ω_z [rad/s]): trot and run turning both ways at Figure 4's speeds and yaw rates
TURNS = ((TROT, 1.0, 0.8), (TROT, 1.0, -0.8), (RUN, 1.8, 0.8), (RUN, 1.8, -0.8))
TURN_SETTLE_S = 1.0
TURN_SECONDS = 5.0
STOP_SPEEDS = (1.0, 1.5, 2.5)
STOP_RAMP_S, STOP_HOLD_S, STOP_AFTER_S = 3.0, 3.0, 4.0
STILL_SPEED = 0.1             # [m/s]: standing still after a stop
SCRIPT_SEEDS = (123, 124, 125)   # each its own terrain map and noise
FIG3C_SECONDS = 7.0
FIG3C_SPEED = 0.5


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """A CSV with a header row as float columns."""
    if not path.is_file():
        raise FileNotFoundError(f"no such data file: {path}")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


class ReplayCommands:
    """Robot i follows the command series ``v_cmd[i]`` (T, 3) sampled at ``times`` (T,), held
    between samples; its gait is ``modes[i]``, a gait id held or AUTO for the froude rule, or,
    with ``modes`` (N, T), ``modes[i]`` is a series of those, sampled and held as the command is."""

    def __init__(self, times: np.ndarray, v_cmd: np.ndarray, modes: np.ndarray) -> None:
        # Rounded as the env's clock is in sample_index: a sample at 0.07000000000000001 s must
        # start on the tick at 0.07 s, not one tick late.
        self.times = np.round(np.asarray(times, dtype=float), 6)
        self.series = np.asarray(v_cmd, dtype=float)
        self.modes = np.asarray(modes)
        if self.series.shape != (len(self.modes), len(self.times), 3):
            raise ValueError(f"v_cmd must be (robots, samples, 3) = ({len(self.modes)}, {len(self.times)}, 3), "
                             f"got {self.series.shape}")
        if self.modes.ndim == 2 and self.modes.shape[1] != len(self.times):
            raise ValueError(f"modes must be (robots,) or (robots, samples) = ({len(self.modes)}, {len(self.times)}), "
                             f"got {self.modes.shape}")
        self.v_cmd = self.series[:, 0].copy()
        first = self.modes_at(np.zeros(len(self.modes), dtype=int))
        self.gait = np.where(first == AUTO, STAND, first)

    def reset(self, ids: np.ndarray) -> None:
        """Replays run on the robot's clock: nothing to reset."""

    def sample_index(self, t: np.ndarray) -> np.ndarray:
        """(N,) the sample each robot's command is at, for its time t (N,)."""
        return np.clip(np.searchsorted(self.times, np.round(t, 6), side="right") - 1, 0, len(self.times) - 1)

    def modes_at(self, k: np.ndarray) -> np.ndarray:
        """(N,) each robot's mode at its sample k (N,)."""
        return self.modes if self.modes.ndim == 1 else self.modes[np.arange(len(k)), k]

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.sample_index(t)
        self.v_cmd = self.series[np.arange(len(k)), k]
        modes = self.modes_at(k)
        self.gait = np.where(modes == AUTO, froude_gaits(self.v_cmd), modes)
        return self.v_cmd, self.gait


@dataclass
class Replay:
    """What one replay recorded, per robot (rows) and tick (columns) until each robot's first fall."""

    t: np.ndarray                 # (T,)
    v_cmd: np.ndarray             # (N, T, 3)
    v_actual: np.ndarray          # (N, T, 3) [v_x, v_y body, ω_z]
    cot: np.ndarray               # (N, T), NaN where |v_cmd| = 0
    power: np.ndarray             # (N, T) CoT's numerator [W], every tick
    torque_saturation: np.ndarray
    external_work: np.ndarray
    contact_error: np.ndarray
    gait: np.ndarray              # (N, T) the scheduler's gait
    commanded_gait: np.ndarray    # (N, T) the gait asked of the scheduler (held, the rule's or π_G's)
    in_transition: np.ndarray     # (N, T) bool, the scheduler blends two gaits (κ)
    base_height: np.ndarray
    tilt: np.ndarray              # (N, T, 2) roll, pitch [rad]
    base_rate: np.ndarray         # (N, T, 2) roll and pitch rates, body frame [rad/s]
    foot_height: np.ndarray       # (N, T, 4) above the ground under each foot [m]
    base_x: np.ndarray            # (N, T) world x [m]
    foot_force: np.ndarray        # (N, T, 4) normal contact force per foot [N] (noise-free sensor)
    foot_contact: np.ndarray      # (N, T, 4) bool, simulator truth
    fell_at: np.ndarray           # (N,) tick of the first fall, or T

    def live(self) -> np.ndarray:
        """(N, T) ticks before each robot's first fall."""
        return np.arange(len(self.t))[None, :] < self.fell_at[:, None]


def roll_pitch(quaternion: np.ndarray) -> np.ndarray:
    w, x, y, z = quaternion.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    return np.stack([roll, pitch], axis=1)


def replay(actor, variant: str, terrain: str, commands: ReplayCommands, seconds: float, seed: int,
           threads: int, before_step=None) -> Replay:
    """Run ``commands`` for ``seconds`` on ``terrain``, one robot per command row.

    ``before_step(env)``, when given, is called before each control tick, with the env as the
    last tick left it (lta_policies.gait_protocols: π_G chooses its rows' next gait there)."""
    n = len(commands.modes)
    env = LocomotionEnv(LocomotionEnvConfig(num_envs=n, variant=variant, threads=threads, seed=seed,
                                            episode_seconds=seconds + 1.0, terrain=terrain,
                                            randomization=NOMINAL, stance_feet=actor.stance_feet,
                                            state_source=DEPLOYED_STATE),
                        commands=commands)
    steps = int(round(seconds / env.dt))
    keys = ("v_cmd", "v_actual", "cot", "power", "torque_saturation", "external_work", "contact_error", "gait",
            "base_height", "tilt", "base_rate", "foot_height", "base_x", "commanded_gait", "in_transition",
            "foot_force", "foot_contact")
    out = {k: [] for k in keys}
    tick_metrics = TickMetrics(np.zeros(n))
    fell_at = np.full(n, steps)
    obs = env.get_observations()
    with torch.inference_mode():
        for k in range(steps):
            if before_step is not None:
                before_step(env)
            obs, _, done, extras = env.step(actor(obs["policy"]))
            fell = done.numpy() & ~extras["time_outs"].numpy()
            fell_at = np.where(fell & (fell_at == steps), k, fell_at)
            step = env.last_step
            truth, sensor, ref, v_cmd = step.truth, step.sensor, step.reference, step.v_cmd
            for name, value in tick_metrics.update(step).items():
                out[name].append(value)
            out["v_cmd"].append(v_cmd.copy())
            out["v_actual"].append(np.concatenate([truth.base_linear_velocity_body[:, :2],
                                                   truth.base_angular_velocity[:, 2:3]], axis=1))
            out["gait"].append(ref.gait.copy())
            out["base_height"].append(truth.base_height.copy())
            out["tilt"].append(roll_pitch(truth.base_quaternion))
            out["base_rate"].append(truth.base_angular_velocity[:, :2].copy())
            out["foot_height"].append(truth.foot_position[..., 2] - truth.foot_ground_height - C.FOOT_RADIUS)
            out["base_x"].append(truth.base_position[:, 0].copy())
            out["commanded_gait"].append(np.array(step.gait))
            out["in_transition"].append(ref.in_transition.copy())
            out["foot_force"].append(sensor.foot_force.copy())
            out["foot_contact"].append(truth.foot_contact.copy())
    env.close()
    arrays = {k: np.stack(v, axis=1) for k, v in out.items()}
    return Replay(t=env.dt * np.arange(1, steps + 1), fell_at=fell_at, **arrays)


def summarise_ticks(rec: Replay, i: int, ticks: np.ndarray) -> dict:
    """The Figure 4 figures of robot i over the ticks ``ticks`` (T,) bool, at least one: the means
    of CoT (where defined), its power P (every tick), τ_%, W_ext and contact error, and cmd_err
    (|x| + |y| + |yaw| mean errors)."""
    err = axis_errors(rec.v_actual[i, ticks], rec.v_cmd[i, ticks]).mean(axis=0)
    cot = rec.cot[i, ticks]
    return {
        "cot": float(np.nanmean(cot)) if np.isfinite(cot).any() else float("nan"),
        "power": float(rec.power[i, ticks].mean()),
        "torque_saturation": float(rec.torque_saturation[i, ticks].mean()),
        "external_work": float(rec.external_work[i, ticks].mean()),
        "contact_error_pct": float(100 * rec.contact_error[i, ticks].mean()),
        "cmd_err": float(err.sum()),
    }


# [m/s] Figure 4's commands above this are its top-speed third (mean 2.37 m/s), which trained
# π_L have fallen short of; split there, cmd_err says how much of it is top speed.
FAST_COMMAND = 2.0


def error_split(v_actual: np.ndarray, v_cmd: np.ndarray) -> dict:
    """Where cmd_err comes from, over ticks of body-frame [v_x, v_y, ω_z] (T, 3) reached and
    commanded: the mean |x|, |y| and |yaw| errors, cmd_err over the ticks with v_x,cmd above
    FAST_COMMAND and over the others, and the mean planar speed reached where v_x,cmd is above it
    (with the mean v_x,cmd there); NaN where no tick is."""
    error = axis_errors(v_actual, v_cmd)
    fast = v_cmd[:, 0] > FAST_COMMAND

    def mean_or_nan(x: np.ndarray) -> float:
        return float(x.mean()) if len(x) else float("nan")

    return {"cmd_err_xyz": [float(e) for e in error.mean(axis=0)],
            "cmd_err_fast": mean_or_nan(error[fast].sum(axis=1)),
            "cmd_err_slow": mean_or_nan(error[~fast].sum(axis=1)),
            "fast_speed": mean_or_nan(np.hypot(v_actual[fast, 0], v_actual[fast, 1])),
            "fast_command": mean_or_nan(v_cmd[fast, 0])}


def summarise(rec: Replay, i: int) -> dict:
    """The Figure 4 figures of robot i over its ticks before any fall."""
    live = rec.live()[i]
    fell = bool(rec.fell_at[i] < len(rec.t))
    fell_at = {"fell_at_s": float(rec.t[rec.fell_at[i]]) if fell else None}
    if not live.any():
        return {"falls": 1, **fell_at}
    return {**summarise_ticks(rec, i, live), **error_split(rec.v_actual[i, live], rec.v_cmd[i, live]),
            "falls": int(fell), **fell_at}


# [m/s] bins of the commanded speed for Figure 4's CoT and P by speed (ours): CoT = P / (m g |v_cmd|)
# grows without bound as |v_cmd| -> 0, so the few slow ticks of the ramps and steps rule its mean.
SPEED_EDGES = (0.0, 0.25, 1.0, float("inf"))


def mean_by_speed(values: np.ndarray, speed: np.ndarray, edges=SPEED_EDGES) -> list[float]:
    """The mean of a per-tick figure (T,) over the ticks whose commanded speed (T,) lies in each
    bin [a, b) of ``edges``, where the figure is defined; NaN for a bin with none."""
    out = []
    for low, high in zip(edges[:-1], edges[1:]):
        picked = values[(speed >= low) & (speed < high) & np.isfinite(values)]
        out.append(float(picked.mean()) if len(picked) else float("nan"))
    return out


def authors_figures(d: dict[str, np.ndarray]) -> dict:
    """The Figure 4 figures of one of the authors' files (``read_columns``): their CoT,
    musculoskeletal, MWE and stability columns (their units), cmd_err, failed."""
    return {"cot": float(d["CoT"].mean()), "torque_saturation": float(d["musculoskeletal"].mean()),
            "external_work": float(d["MWE"].mean()), "contact_error_pct": float(d["stability"].mean()),
            "cmd_err": float(d["cmd_err"].mean()), "falls": int(d["failed"].max()),
            "cot_by_speed": mean_by_speed(d["CoT"], np.hypot(d["vel_cmd_x"], d["vel_cmd_y"])),
            # their base_vel_* are body-frame: |x| + |y| + |yaw| of them is their cmd_err column
            **error_split(np.stack([d["base_vel_x"], d["base_vel_y"], d["base_vel_yaw"]], axis=1),
                          np.stack([d["vel_cmd_x"], d["vel_cmd_y"], d["vel_cmd_yaw"]], axis=1))}


def authors_fig4(paper_data: Path) -> dict[str, dict]:
    """The same figures from the authors' Figure 4 files; empty without the files."""
    table = {}
    for label, name in FIG4_FILES.items():
        if not (paper_data / name).is_file():
            continue
        table[label] = authors_figures(read_columns(paper_data / name))
    return table


def fig4_command() -> tuple[np.ndarray, np.ndarray]:
    """The Figure 4 command script: sample times (T,) [s] and commands (T, 3) [v_x, v_y, ω_z]."""
    script = load_script(FIG4_COMMAND)
    return np.array([step.t for step in script]), np.array([[step.vx, step.vy, step.wz] for step in script])


def fig4_runs() -> tuple[np.ndarray, list[str]]:
    """The reference runs of Figure 4: the froude rule, then each moving gait held (modes, labels)."""
    return np.array([AUTO, *MOVING_GAITS]), ["froude rule", *(f"{NAMES[g]} held" for g in MOVING_GAITS)]


def fig4(actor, variant: str, seed: int, threads: int, terrains=FIG4_TERRAINS, paper_data: Path = PAPER_DATA,
         seconds: float | None = None) -> dict:
    """``seconds``: replay only the start of the command (tests); default all of it."""
    times, series = fig4_command()
    seconds = float(times[-1]) if seconds is None else seconds
    modes, labels = fig4_runs()
    result = {"ours": {}, "authors": authors_fig4(paper_data), "seconds": seconds}
    for terrain in terrains:
        commands = ReplayCommands(times, np.broadcast_to(series, (len(modes), *series.shape)), modes)
        rec = replay(actor, variant, terrain, commands, seconds, seed, threads)
        result["ours"][terrain] = {label: summarise(rec, i) for i, label in enumerate(labels)}
    return result


def format_fig4(result: dict) -> str:
    head = "| run | CoT | τ_% | W_ext | contact error % | cmd_err | falls |"
    lines = [f"### Figure 4 command replayed, {result['seconds']:.0f} s (ours; CoT, τ_% and W_ext as "
             "lta_policies.metrics defines them; figures over the ticks before a fall)", "", head, "|---|---|---|---|---|---|---|"]

    def row(label: str, r: dict) -> str:
        falls = f"{r['falls']} (at {r['fell_at_s']:.2f} s)" if r.get("fell_at_s") is not None else str(r["falls"])
        if "cot" not in r:
            return f"| {label} | fell at once | | | | | {falls} |"
        return (f"| {label} | {r['cot']:.3f} | {r['torque_saturation']:.4f} | {r['external_work']:.3f} | "
                f"{r['contact_error_pct']:.1f} | {r['cmd_err']:.3f} | {falls} |")

    for terrain, runs in result["ours"].items():
        lines += [row(f"{terrain}: {label}", r) for label, r in runs.items()]
    if result["authors"]:
        lines += ["", "The authors' files (their own units for CoT, τ_% and W_ext; contact error and cmd_err "
                  "compare):", "", head, "|---|---|---|---|---|---|---|"]
        lines += [row(label, r) for label, r in result["authors"].items()]
    fast = f"{FAST_COMMAND:g}"
    lines += ["", f"Where cmd_err comes from (v_x,cmd > {fast} m/s is the top-speed third of the command):",
              "", f"| run | x / y / yaw error | cmd_err at v_x,cmd ≤ {fast} | cmd_err at v_x,cmd > {fast} | "
              "speed reached there (asked) |", "|---|---|---|---|---|"]
    split_rows = [(f"{terrain}: {label}", r) for terrain, runs in result["ours"].items() for label, r in runs.items()]
    split_rows += [(f"authors: {label}", r) for label, r in result["authors"].items()]
    for label, r in split_rows:
        if "cmd_err_xyz" in r:
            x, y, yaw = r["cmd_err_xyz"]
            lines.append(f"| {label} | {x:.3f} / {y:.3f} / {yaw:.3f} | {r['cmd_err_slow']:.3f} | {r['cmd_err_fast']:.3f} | "
                         f"{r['fast_speed']:.2f} ({r['fast_command']:.2f}) m/s |")
    return "\n".join(lines) + "\n"


def settled_axis_errors(rec, settle_s: float) -> np.ndarray:
    """(N, 3) each robot's mean |v - v_cmd| per axis over its live ticks from settle_s on; NaN where none."""
    errors = np.full((len(rec.fell_at), 3), np.nan)
    settled = rec.live() & (rec.t >= settle_s)[None, :]
    for i, mask in enumerate(settled):
        if mask.any():
            errors[i] = axis_errors(rec.v_actual[i, mask], rec.v_cmd[i, mask]).mean(axis=0)
    return errors


def sideways(actor, variant: str, seed: int, threads: int, terrains=SIDEWAYS_TERRAINS) -> dict:
    times = np.array([0.0, 0.5])
    series = np.array([[[0.0, 0.0, 0.0], [0.0, vy, 0.0]] for vy in SIDEWAYS_VY])
    commands = lambda: ReplayCommands(times, series, np.full(len(SIDEWAYS_VY), TROT))  # noqa: E731
    result = {}
    for terrain in terrains:
        rec = replay(actor, variant, terrain, commands(), SIDEWAYS_SECONDS, seed, threads)
        errors = settled_axis_errors(rec, SIDEWAYS_SETTLE_S)
        result[terrain] = {}
        for i, vy in enumerate(SIDEWAYS_VY):
            # v_x,cmd is 0, so the x error is the forward drift.
            result[terrain][f"{vy:+.1f}"] = {"vy_error": float(errors[i, 1]), "vx_drift": float(errors[i, 0]),
                                             "falls": int(rec.fell_at[i] < len(rec.t))}
    return result


def turns(actor, variant: str, seed: int, threads: int, terrains=SIDEWAYS_TERRAINS) -> dict:
    """Each of TURNS held from the start: per terrain and case, the mean |v_y| (the slip; v_y,cmd
    is 0), |v_x - v_x,cmd| and |ω_z - ω_z,cmd| after TURN_SETTLE_S, and falls."""
    series = np.array([[[vx, 0.0, wz]] for _, vx, wz in TURNS])
    modes = np.array([gait for gait, _, _ in TURNS])
    result = {}
    for terrain in terrains:
        rec = replay(actor, variant, terrain, ReplayCommands(np.zeros(1), series, modes), TURN_SECONDS, seed, threads)
        errors = settled_axis_errors(rec, TURN_SETTLE_S)
        result[terrain] = {}
        for i, (gait, vx, wz) in enumerate(TURNS):
            error = errors[i]
            result[terrain][f"{NAMES[gait]} {vx:.1f} m/s, {wz:+.1f} rad/s"] = {
                "x_error": float(error[0]), "slip": float(error[1]), "yaw_error": float(error[2]),
                "falls": int(rec.fell_at[i] < len(rec.t))}
    return result


def stops(actor, variant: str, seed: int, threads: int, terrains=SIDEWAYS_TERRAINS) -> dict:
    dt = C.CONTROL_DT
    stop_at = STOP_RAMP_S + STOP_HOLD_S
    seconds = stop_at + STOP_AFTER_S
    times = dt * np.arange(int(round(seconds / dt)))
    ramp = np.clip(times / STOP_RAMP_S, 0.0, 1.0) * (times < stop_at)
    series = np.zeros((len(STOP_SPEEDS), len(times), 3))
    series[:, :, 0] = np.asarray(STOP_SPEEDS)[:, None] * ramp[None, :]
    result = {}
    for terrain in terrains:
        rec = replay(actor, variant, terrain, ReplayCommands(times, series, np.full(len(STOP_SPEEDS), AUTO)),
                     seconds, seed, threads)
        result[terrain] = {}
        for i, speed in enumerate(STOP_SPEEDS):
            live, fell = rec.live()[i], rec.fell_at[i] < len(rec.t)
            speed_xy = np.linalg.norm(rec.v_actual[i, :, :2], axis=1)
            moving = np.flatnonzero((rec.t >= stop_at) & (speed_xy > STILL_SPEED))
            still_after = float("nan") if fell else (rec.t[moving[-1]] - stop_at + dt if len(moving) else 0.0)
            before_stop = live & (rec.t > stop_at - 1.0) & (rec.t < stop_at)
            reached = float(rec.v_actual[i, before_stop, 0].mean()) if before_stop.any() else float("nan")
            result[terrain][f"{speed:.1f}"] = {"speed_reached": reached, "still_after_s": float(still_after),
                                               "falls": int(fell), "fell_at_s": float(rec.t[rec.fell_at[i]]) if fell else None,
                                               "stood": bool(not fell and rec.gait[i, -1] == STAND)}
    return result


def format_profiles(side: dict, stop: dict, turn: dict | None = None) -> str:
    lines = []
    if turn:
        lines += [f"### Turns: each gait and command held (means over t >= {TURN_SETTLE_S:.0f} s; v_y,cmd = 0)", "",
                  "| terrain | gait, v_x, ω_z cmd | mean abs v_y (slip) | mean abs v_x error | mean abs ω_z error | falls |",
                  "|---|---|---|---|---|---|"]
        for terrain, runs in turn.items():
            lines += [f"| {terrain} | {case} | {r['slip']:.3f} | {r['x_error']:.3f} | {r['yaw_error']:.3f} | {r['falls']} |"
                      for case, r in runs.items()]
        lines.append("")
    if side:
        lines += [f"### Sideways: trot at v_x = 0 and v_y as commanded (means over t >= {SIDEWAYS_SETTLE_S:.0f} s)",
                  "", "| terrain | v_y cmd | mean abs v_y error | mean abs v_x drift | falls |", "|---|---|---|---|---|"]
        for terrain, runs in side.items():
            lines += [f"| {terrain} | {vy} | {r['vy_error']:.3f} | {r['vx_drift']:.3f} | {r['falls']} |"
                      for vy, r in runs.items()]
        lines.append("")
    if stop:
        lines += [f"### Stops: froude rule, ramp to the speed over {STOP_RAMP_S:.0f} s, hold {STOP_HOLD_S:.0f} s, "
                  "then the command steps to zero", "",
                  "| terrain | speed cmd | speed reached | still (< 0.1 m/s) after [s] | in stand at the end | falls |",
                  "|---|---|---|---|---|---|"]
        for terrain, runs in stop.items():
            lines += [f"| {terrain} | {s} | {r['speed_reached']:.2f} | "
                      f"{'fell at %.2f s' % r['fell_at_s'] if r['falls'] else '%.2f' % r['still_after_s']} | "
                      f"{'yes' if r['stood'] else 'no'} | {r['falls']} |" for s, r in runs.items()]
        lines.append("")
    return "\n".join(lines)


def bringup_scripts() -> list[Path]:
    """The ROS stack's demo and its command profiles (lta_bringup's data; found, not imported)."""
    spec = importlib.util.find_spec("lta_bringup")
    if spec is None or spec.origin is None:
        raise FileNotFoundError("lta_bringup is not installed: give the scripts to replay")
    data = Path(spec.origin).parent / "data"
    return [data / "demo.yaml", *sorted((data / "profiles").glob("*.yaml"))]


def script_series(scripts: list[list[Step]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Scripts on one time base: sample times (T,), commands (N, T, 3), modes (N, T) (a gait or
    AUTO) and each script's end (N,) [s], its last entry's time; after it, its last entry holds."""
    times = np.unique([step.t for script in scripts for step in script])
    series = np.zeros((len(scripts), len(times), 3))
    modes = np.zeros((len(scripts), len(times)), dtype=int)
    for i, script in enumerate(scripts):
        entries = [step_at(script, t) for t in times]
        series[i] = [[e.vx, e.vy, e.wz] for e in entries]
        modes[i] = [e.gait for e in entries]
    return times, series, modes, np.array([script[-1].t for script in scripts])


def scripts(actor, variant: str, paths: list[Path], seeds=SCRIPT_SEEDS, threads: int = 1,
            terrains=TERRAINS, seconds: float | None = None) -> dict:
    """Each script replayed on each terrain, once per seed (its own terrain map and noise):
    falls (judged from the simulator truth, until the script's end) and the mean cmd_err of the runs
    that stayed up. ``seconds``: replay only the start (tests)."""
    times, series, modes, ends = script_series([load_script(path) for path in paths])
    seconds = float(ends.max()) if seconds is None else seconds
    result = {}
    for terrain in terrains:
        runs = {path.stem: {"falls": 0, "runs": len(seeds), "fell_at_s": [], "cmd_err": []} for path in paths}
        for seed in seeds:
            rec = replay(actor, variant, terrain, ReplayCommands(times, series, modes), seconds, seed, threads)
            for i, path in enumerate(paths):
                run = runs[path.stem]
                within = rec.t <= ends[i]
                if rec.fell_at[i] < len(rec.t) and within[rec.fell_at[i]]:
                    run["falls"] += 1
                    run["fell_at_s"].append(round(float(rec.t[rec.fell_at[i]]), 2))
                else:
                    run["cmd_err"].append(summarise_ticks(rec, i, within)["cmd_err"])
        for run in runs.values():
            run["cmd_err"] = float(np.mean(run["cmd_err"])) if run["cmd_err"] else float("nan")
        result[terrain] = runs
    return {"seconds": seconds, "seeds": list(seeds), "terrains": result}


def format_scripts(result: dict) -> str:
    terrains = list(result["terrains"])
    names = list(result["terrains"][terrains[0]])
    lines = [f"### Command scripts, froude rule where a script says auto (seeds {', '.join(map(str, result['seeds']))}:"
             " falls of the runs, and the mean cmd_err of those that stayed up)", "",
             "| script | " + " | ".join(terrains) + " |", "|---|" + "---|" * len(terrains)]
    for name in names:
        cells = []
        for terrain in terrains:
            r = result["terrains"][terrain][name]
            fell = f" (at {', '.join(f'{t:.1f}' for t in r['fell_at_s'])} s)" if r["fell_at_s"] else ""
            error = f"{r['cmd_err']:.3f}" if np.isfinite(r["cmd_err"]) else "all fell"
            cells.append(f"{r['falls']} of {r['runs']}{fell}, {error}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass
class Fig3cSeries:
    """One run of the Figure 3c plot: a column of base height, orientation error and foot heights."""

    title: str
    t: np.ndarray                 # (T,) [s]
    base_height: np.ndarray       # (T,) [m]
    tilt_deg: np.ndarray          # (T,) |roll, pitch| [deg], the desired orientation is level
    foot_height: np.ndarray       # (T, 4) [m], FL FR RL RR


def tilt_deg(roll_pitch_rad: np.ndarray) -> np.ndarray:
    """Figure 3c's |ω̄_B^err|, the magnitude of the orientation error: |(roll, pitch)| [deg] of (..., 2) [rad]."""
    return np.degrees(np.linalg.norm(roll_pitch_rad, axis=-1))


def fig3c_replay(actor, variant: str, seed: int, threads: int, seconds: float = FIG3C_SECONDS) -> Replay:
    """One robot trotting at 0.5 m/s over the bars for ``seconds`` (the protocol's 7 s; fewer in tests)."""
    commands = ReplayCommands(np.array([0.0]), np.array([[[FIG3C_SPEED, 0.0, 0.0]]]), np.array([TROT]))
    return replay(actor, variant, "steps", commands, seconds, seed, threads)


def fig3c_figures(rec: Replay) -> dict:
    """The summary figures of a Figure 3c replay, over the ticks before the fall."""
    tilt = tilt_deg(rec.tilt[0])
    live = rec.live()[0]
    if not live.any():   # fell on the first tick
        nan = float("nan")
        return {"falls": 1, "distance_m": 0.0, "base_height_mean": nan, "base_height_std": nan,
                "tilt_deg_mean": nan, "tilt_deg_max": nan}
    return {"falls": int(rec.fell_at[0] < len(rec.t)),
            "distance_m": float(rec.base_x[0, live][-1] - rec.base_x[0, 0]),
            "base_height_mean": float(rec.base_height[0, live].mean()),
            "base_height_std": float(rec.base_height[0, live].std()),
            "tilt_deg_mean": float(tilt[live].mean()), "tilt_deg_max": float(tilt[live].max())}


def fig3c_series(rec: Replay, title: str) -> Fig3cSeries:
    """The plot's column of a replay, up to its fall (after a fall the env has respawned the robot)."""
    end = rec.fell_at[0]
    title += f", fell at {rec.t[end]:.2f} s" if end < len(rec.t) else ""
    return Fig3cSeries(title, rec.t[:end], rec.base_height[0, :end], tilt_deg(rec.tilt[0, :end]),
                       rec.foot_height[0, :end])


def authors_fig3c(paper_data: Path = PAPER_DATA) -> Fig3cSeries | None:
    """The authors' π_L^bio run (data_fig3_fig3c_pi_bio.csv); None without the file."""
    path = paper_data / "data_fig3_fig3c_pi_bio.csv"
    if not path.is_file():
        return None
    d = read_columns(path)
    return Fig3cSeries("authors (data_fig3_fig3c_pi_bio.csv)", d["time"], d["base_pos_z"],
                       tilt_deg(np.stack([d["base_ang_roll"], d["base_ang_pitch"]], axis=1)),
                       np.stack([d[f"{leg}_foot_pos_z"] for leg in C.LEG_NAMES], axis=1))


def series_figures(run: Fig3cSeries) -> dict:
    return {"base_height_mean": float(run.base_height.mean()), "base_height_std": float(run.base_height.std()),
            "tilt_deg_mean": float(run.tilt_deg.mean()), "tilt_deg_max": float(run.tilt_deg.max())}


def fig3c(actor, variant: str, seed: int, threads: int, out_png: Path, paper_data: Path = PAPER_DATA) -> dict:
    """Trot at 0.5 m/s over the bars; a plot beside the authors' run, and summary figures."""
    rec = fig3c_replay(actor, variant, seed, threads)
    result = fig3c_figures(rec)
    runs = [fig3c_series(rec, "ours (MuJoCo)")]
    authors = authors_fig3c(paper_data)
    if authors is not None:
        result["authors"] = series_figures(authors)
        runs.append(authors)
    plot_fig3c(runs, out_png)
    return result


def plot_fig3c(runs: list[Fig3cSeries], out_png: Path) -> None:
    """A column per run: base height, orientation error and foot heights, each row on one scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(runs), sharex=True, sharey="row", squeeze=False,
                             figsize=(5.5 * len(runs), 7))
    for col, run in enumerate(runs):
        axes[0, col].plot(run.t, run.base_height)
        axes[0, col].set_title(run.title, fontsize=10)
        axes[1, col].plot(run.t, run.tilt_deg)
        for leg, name in enumerate(C.LEG_NAMES):
            axes[2, col].plot(run.t, run.foot_height[:, leg], label=name, lw=0.8)
        axes[2, col].set_xlabel("time [s]")
    axes[0, 0].set_ylabel("base height [m]")
    axes[1, 0].set_ylabel("orientation error [deg]")
    axes[2, 0].set_ylabel("foot height [m]")
    axes[2, -1].legend(loc="upper right", ncol=4, fontsize=7)
    fig.suptitle(f"Figure 3c: trot at {FIG3C_SPEED} m/s over 0.05 m bars")
    fig.tight_layout()
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
