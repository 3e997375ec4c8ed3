"""π_G's evaluation protocols, the paper's Figures 4 and 5: the command replays of
lta_policies.profiles (estimator in the loop, sensor noise on, nominal robot, no ROS) with π_G
choosing the gait of some of the robots (command line: ``python -m lta_policies.evaluate gait``).

``fig4`` (Figure 4): the authors' command (profiles.FIG4_COMMAND: 25 s, v_x up to 2.5 m/s, ω_z
±0.95 rad/s, steps to zero) on flat ground and h2, one env per terrain and seed (the seed also
draws the fractal terrain): the froude rule, each moving gait held by π_L, and each π_G choosing.
Per run, over its ticks before a fall and averaged over the seeds: CoT, τ_%, |W_ext|, contact
error, cmd_err; falls over the seeds; the gait π_G asked for (usage, and the share of
zero-command ticks in stand); beside the authors' π_G and trot held (their data_fig4_*.csv).
Plots: the radar (each metric normalised to the best performer: 1 = best) and the gait timeline.

``fig5`` (Figure 5): a sweep of v_x over ``--speeds`` speeds from 0 to ``--top-speed`` on h0
(flat) and h3, one robot per speed and policy (π_G^uni and the single-metric variants, with trot
and run held to place λ^CoT), each ramping to its speed over 1 s (RAMP_S) and measured over the last
``--measure-s`` (10 s: 1000 ticks, the paper's "1000 samples"). Per speed: gait usage, transition
phases (no gait above 75 % of the ticks, the paper's definition), CoT, τ_%, the peak foot force
f_grf (the median of each tick's largest), |W_ext|, contact error, stride-duration CV and the mean
gait id; the correlation matrix of these over the speeds (Fig. 5b).

The command line, tables and files: lta_policies.evaluate_gait; the plots:
lta_policies.gait_protocol_plots.
"""

from __future__ import annotations

import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lta_bgs.gaits import AMBLE, BOUND, HOP, LIMP, NAMES, NUM_GAITS, PRONK, RUN, STAND, TROT
from lta_policies import profiles
from lta_policies.commands import still_rows
from lta_policies.gait_observation import choose_gaits, chooses_at, command_rate
from lta_core import constants as C

LEARNED = -1                 # a replay mode: the gait this robot's π_G chooses
TRANSITION_SHARE = 75.0      # [%] a speed where no gait has more than this is in a transition phase
# The authors' gait_id enum (shared/paper_data/README.md) -> ours; 42 ("the policy chooses") has none.
AUTHORS_GAIT_IDS = {0: STAND, 3: TROT, 4: RUN, 7: BOUND, 9: PRONK, 11: LIMP, 12: AMBLE, 13: HOP}
AUTHORS_RUNS = {"gs_unified": "π_G uni", "trot": "trot held"}
AUTHORS_TERRAINS = {"flat": "flat", "terr": "h2"}
TERRAIN_ALIASES = {"h0": "flat"}     # the paper's h_terr^0 is flat ground (terr_freq 0)
FIG5_TERRAINS = ("h0", "h3")
FIG5_REFERENCE_GAITS = (TROT, RUN)   # held beside the π_G sweep: their CoT curves cross at λ^CoT
RAMP_S = 1.0                         # fig5: each robot reaches its speed linearly over this
MIN_SWING_S = 0.05                   # a shorter time in the air is no new stride (stride_cv)
RADAR_METRICS = ("cot", "torque_saturation", "external_work_abs", "contact_error_pct")
METRIC_LABELS = {"cot": "CoT", "power": "P [W]", "torque_saturation": "τ_%", "foot_force": "f_grf [N]",
                 "external_work_abs": "|W_ext| [J]", "contact_error_pct": "c_err [%]", "stride_cv": "stride CV",
                 "cmd_err": "cmd_err", "mean_gait": "mean gait id"}
BY_SPEED = {"cot_by_speed": "cot", "power_by_speed": "power"}   # per commanded-speed bin (profiles.SPEED_EDGES)
FIG5_METRICS = ("cot", "torque_saturation", "foot_force", "external_work_abs", "contact_error_pct", "stride_cv",
                "mean_gait")


# --- the pure parts: each figure's rule ---------------------------------------------------------
def stride_cv(contact: np.ndarray, dt: float, min_swing_s: float = MIN_SWING_S) -> float:
    """Stride-duration coefficient of variation (Methods, "Stability": the animal studies' measure)
    of contacts (T, 4): a stride is the time between two touchdowns of a foot, pooled over the
    feet; std / mean, NaN with fewer than two strides. A touchdown after less than ``min_swing_s``
    in the air is the same stance (a scuff or a bounce); a window that begins in the air counts
    that swing from the window's start."""
    contact = np.asarray(contact, bool)
    min_air = max(1, int(round(min_swing_s / dt)))
    strides = []
    for leg in range(contact.shape[1]):
        edges = np.diff(contact[:, leg].astype(np.int8), prepend=np.int8(1))   # in the air at the start: a lift-off
        liftoffs, touchdowns = np.flatnonzero(edges == -1), np.flatnonzero(edges == 1)
        before = np.searchsorted(liftoffs, touchdowns) - 1     # the lift-off that began each swing
        swung = (before >= 0) & (touchdowns - liftoffs[np.maximum(before, 0)] >= min_air)
        strides.append(np.diff(touchdowns[swung]))
    strides = np.concatenate(strides)
    if len(strides) < 2:
        return float("nan")
    return float(strides.std() / strides.mean())


def transition_speeds(usage_pct: np.ndarray, share: float = TRANSITION_SHARE) -> np.ndarray:
    """(S,) bool from gait usage (S, G) [%] per speed: the speeds in a transition phase, where no
    gait has more than ``share`` % of the ticks (Results, "Comparison Between Robot and Animal Gait
    Selection"). A speed with no ticks (NaN row) is in none."""
    usage = np.asarray(usage_pct, dtype=float)
    measured = np.isfinite(usage).all(axis=1)
    return measured & (np.where(measured[:, None], usage, 0.0).max(axis=1) <= share)


def transition_phases(speeds: np.ndarray, in_transition: np.ndarray) -> list[tuple[float, float]]:
    """The runs of consecutive transition speeds as (first, last) speed pairs."""
    phases, start = [], None
    for k, flag in enumerate(in_transition):
        if flag and start is None:
            start = k
        if start is not None and (not flag or k == len(in_transition) - 1):
            end = k if flag else k - 1
            phases.append((float(speeds[start]), float(speeds[end])))
            start = None
    return phases


def leaves_trot_at(speeds: np.ndarray, trot_pct: np.ndarray) -> float | None:
    """The first speed where trot has under half the ticks after it had half or more at a lower
    one: where π_G gives trot up for a faster gait, not the slow speeds it stands through before it
    trots. None when it never trots, or never gives trot up."""
    trots = np.flatnonzero((speeds > 0) & (trot_pct >= 50.0))
    if not len(trots):
        return None
    later = np.flatnonzero((np.arange(len(speeds)) > trots[0]) & (trot_pct < 50.0))
    return float(speeds[later[0]]) if len(later) else None


def cot_optimal_speed(speeds: np.ndarray, cot_slow: np.ndarray, cot_fast: np.ndarray) -> float | None:
    """λ^CoT: the speed where the fast gait's CoT first falls below the slow gait's (linear between
    the two speeds around the crossing); None when it never does."""
    diff = np.asarray(cot_fast, dtype=float) - np.asarray(cot_slow, dtype=float)
    for k in range(1, len(diff)):
        if np.isfinite(diff[k - 1]) and np.isfinite(diff[k]) and diff[k - 1] > 0 >= diff[k]:
            s0, s1 = speeds[k - 1], speeds[k]
            return float(s0 + (s1 - s0) * diff[k - 1] / (diff[k - 1] - diff[k]))
    return None


def correlation_matrix(columns: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """Pearson r of each pair of columns (each (S,)), over the rows where both are finite; NaN
    where fewer than three such rows or a column is constant there."""
    names = list(columns)
    out = np.full((len(names), len(names)), np.nan)
    for a, x in enumerate(names):
        for b, y in enumerate(names):
            u, v = np.asarray(columns[x], float), np.asarray(columns[y], float)
            ok = np.isfinite(u) & np.isfinite(v)
            if ok.sum() >= 3 and u[ok].std() > 1e-12 and v[ok].std() > 1e-12:
                out[a, b] = np.corrcoef(u[ok], v[ok])[0, 1]
    return names, out


def radar_scores(values: dict[str, dict[str, float]], metrics=RADAR_METRICS) -> dict[str, dict[str, float]]:
    """Each performer's metrics normalised to the best performer, as Figure 4's radar: score =
    min over performers of |m| / own |m| (all four are minimised): 1 for the best, towards 0 for
    worse. NaN where a performer has no value; a zero best scores 1 alone."""
    scores = {label: {} for label in values}
    for m in metrics:
        magnitude = {label: abs(v[m]) for label, v in values.items() if np.isfinite(v.get(m, np.nan))}
        best = min(magnitude.values(), default=np.nan)
        for label in values:
            own = magnitude.get(label)
            if own is None:
                scores[label][m] = float("nan")
            elif own == 0.0:
                scores[label][m] = 1.0
            else:
                scores[label][m] = float(best / own)
    return scores


def gait_usage_pct(gaits: np.ndarray) -> np.ndarray:
    """(8,) the share of ticks [%] in each gait; NaN without ticks."""
    gaits = np.asarray(gaits, dtype=int)
    if not len(gaits):
        return np.full(NUM_GAITS, np.nan)
    return 100.0 * np.bincount(gaits, minlength=NUM_GAITS)[:NUM_GAITS] / len(gaits)


def sweep_command(speeds: np.ndarray, seconds: float, dt: float, ramp_s: float = RAMP_S) -> tuple[np.ndarray, np.ndarray]:
    """Figure 5's command, sampled at the control rate: robot i ramps v_x from 0 to speeds[i] over
    ``ramp_s`` and holds it. Returns times (T,) and commands (N, T, 3)."""
    times = dt * np.arange(int(round(seconds / dt)) + 1)
    series = np.zeros((len(speeds), len(times), 3))
    series[:, :, 0] = np.asarray(speeds, dtype=float)[:, None] * np.clip(times / ramp_s, 0.0, 1.0)[None, :]
    return times, series


# --- π_G in the replay loop ---------------------------------------------------------------------
@dataclass(frozen=True)
class GaitPolicy:
    """A deployed π_G, named, with the π_G step in control ticks it was trained at."""

    name: str
    path: Path
    actor: torch.nn.Module
    ratio: int = 1


class ChosenReplayCommands(profiles.ReplayCommands):
    """profiles.ReplayCommands where a robot whose mode is LEARNED takes the gait in ``chosen``
    (set by a GaitChooser), and which reports the command's rate ``v_dot`` (N, 3) for o_G: the
    step from the last sample over the sample interval (Figure 4's script and Figure 5's sweep
    are sampled at the control rate, so this is the rate the robot is given; on the authors'
    Figure 4 file it is their acc_cmd columns)."""

    def __init__(self, times: np.ndarray, v_cmd: np.ndarray, modes: np.ndarray) -> None:
        super().__init__(times, v_cmd, modes)
        self.learned = self.modes == LEARNED
        self.chosen = np.full(len(self.modes), STAND)
        self.rates = np.zeros_like(self.series)
        if len(self.times) > 1:
            self.rates[:, 1:] = command_rate(self.series[:, 1:], self.series[:, :-1], np.diff(self.times)[None, :, None])
        self.v_dot = self.rates[:, 0].copy()

    def update(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, gait = super().update(t)
        self.v_dot = self.rates[np.arange(len(self.modes)), self.sample_index(t)]
        self.gait = np.where(self.learned, self.chosen, gait)
        return self.v_cmd, self.gait


class GaitChooser:
    """Each π_G chooses the gait of its rows, called before each control tick (profiles.replay's
    ``before_step``). The order is GaitEnv's: o_G from the state, β_G and command the last tick
    left, Γ*_{t−1} the last choice (stand at an episode's start); the choice is the gait of the
    next tick. A π_G trained at ``ratio`` ticks per step chooses every ``ratio`` ticks."""

    def __init__(self, commands: ChosenReplayCommands, policies: list[GaitPolicy], rows: list[np.ndarray]) -> None:
        self.commands, self.policies, self.rows = commands, policies, rows
        self.last_gait = np.full(len(commands.modes), STAND)
        self.tick = 0

    def __call__(self, env) -> None:
        fresh = env.episode_length_buf.numpy() == 0     # start or respawn: Γ*_{t−1} is the reset gait
        self.last_gait[fresh] = STAND
        state, beta_g = env.state.vector(), env.reference.beta_G
        for policy, rows in zip(self.policies, self.rows):
            if not chooses_at(self.tick, policy.ratio):
                continue
            gait = choose_gaits(policy.actor, state[rows], beta_g[rows], env.v_cmd[rows], self.commands.v_dot[rows],
                                self.last_gait[rows], policy.name)
            self.commands.chosen[rows] = gait
            self.last_gait[rows] = gait
        self.tick += 1


class Progress:
    """A progress line every ``every_s`` simulated seconds (``before_step`` hook)."""

    def __init__(self, label: str, seconds: float, every_s: float = 5.0) -> None:
        self.label, self.seconds, self.every = label, seconds, max(1, int(round(every_s / C.CONTROL_DT)))
        self.tick, self.start = 0, time.perf_counter()

    def __call__(self, env) -> None:
        if self.tick and self.tick % self.every == 0:
            print(f"[{self.label}]   {self.tick * C.CONTROL_DT:.0f} / {self.seconds:.0f} s simulated, "
                  f"{time.perf_counter() - self.start:.0f} s", flush=True)
        self.tick += 1


def run_replay(locomotion, times, series, modes, policies: list[GaitPolicy], terrain: str, seconds: float,
               seed: int, threads: int, label: str) -> profiles.Replay:
    """profiles.replay of ``series`` (N, T, 3) with modes (N,): held gaits, AUTO, or LEARNED (the
    LEARNED rows go to the policies in order, ``len(policies)`` blocks of equal size)."""
    commands = ChosenReplayCommands(times, series, modes)
    learned = np.flatnonzero(modes == LEARNED)
    rows = np.array_split(learned, len(policies)) if policies else []
    chooser, progress = GaitChooser(commands, policies, rows), Progress(label, seconds)

    def before_step(env) -> None:
        chooser(env)
        progress(env)

    return profiles.replay(locomotion, "bio", terrain, commands, seconds, seed, threads, before_step=before_step)


def gait_figures(rec: profiles.Replay, i: int, ticks: np.ndarray) -> dict:
    """Robot i over ``ticks`` (T,) bool: profiles.summarise_ticks' figures, and |W_ext| (the
    magnitude: W_ext has a sign, the authors' MWE never does), f_grf (the median over the ticks
    of the largest foot force: the peak load of the stance feet, robust to the one-tick impacts
    of thousands of N before a fall), the stride CV, the gait asked for (usage %, mean id) and the
    share of zero-command ticks in stand."""
    if not ticks.any():
        nan = float("nan")
        return {**{k: nan for k in (*METRIC_LABELS, "stand_at_zero_pct")}, "usage_pct": [nan] * NUM_GAITS,
                **{key: [nan] * (len(profiles.SPEED_EDGES) - 1) for key in BY_SPEED}}
    chosen = rec.commanded_gait[i, ticks]
    still = still_rows(rec.v_cmd[i, ticks])
    speed = np.linalg.norm(rec.v_cmd[i, ticks, :2], axis=-1)
    return {
        **profiles.summarise_ticks(rec, i, ticks),
        **{key: profiles.mean_by_speed(getattr(rec, figure)[i, ticks], speed) for key, figure in BY_SPEED.items()},
        "external_work_abs": float(np.abs(rec.external_work[i, ticks]).mean()),
        "foot_force": float(np.median(rec.foot_force[i, ticks].max(axis=1))),
        "stride_cv": stride_cv(rec.foot_contact[i, ticks], C.CONTROL_DT),
        "mean_gait": float(chosen.mean()),
        "usage_pct": gait_usage_pct(chosen).tolist(),
        "stand_at_zero_pct": float(100 * (chosen[still] == STAND).mean()) if still.any() else float("nan"),
    }


def mean_over_runs(runs: list[dict]) -> dict:
    """Several runs' figures (seeds, robots) as one: the mean of each figure over the runs that
    have it, the usage elementwise; ``falls`` counts the runs that fell, of ``runs``."""
    out = {"runs": len(runs), "falls": int(sum(r["falls"] for r in runs))}
    for key in (*METRIC_LABELS, "stand_at_zero_pct"):
        values = np.array([r[key] for r in runs], dtype=float)
        out[key] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
    # A run's usage row is all NaN (no ticks) or all finite: every column then has a value.
    usage = np.array([r["usage_pct"] for r in runs], dtype=float)
    measured = np.isfinite(usage).all(axis=1)
    out["usage_pct"] = (usage[measured].mean(axis=0) if measured.any() else np.full(NUM_GAITS, np.nan)).tolist()
    for key in BY_SPEED:
        by_speed = np.array([r[key] for r in runs], dtype=float)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)   # a bin no run reached stays NaN
            out[key] = np.nanmean(by_speed, axis=0).tolist()
    out["fell_at_s"] = [r["fell_at_s"] for r in runs if r.get("fell_at_s") is not None]
    return out


# --- Figure 4 -----------------------------------------------------------------------------------
def fig4(locomotion, policies: list[GaitPolicy], terrains, seeds, threads: int, paper_data: Path,
         seconds: float | None = None) -> dict:
    """``seconds``: replay only the command's start (tests); default all of it (25 s)."""
    times, series = profiles.fig4_command()
    seconds = float(times[-1]) if seconds is None else float(seconds)
    ref_modes, ref_labels = profiles.fig4_runs()
    modes = np.array([*ref_modes, *([LEARNED] * len(policies))])
    labels = [*(f"π_G {p.name}" for p in policies), *ref_labels]
    order = [*range(len(ref_modes), len(modes)), *range(len(ref_modes))]   # π_G first in the tables
    result = {"seconds": seconds, "seeds": list(seeds), "ours": {}, "per_seed": {}, "timeline": {},
              "authors": authors_fig4(paper_data)}
    jobs, done, start = [(t, s) for t in terrains for s in seeds], 0, time.perf_counter()
    for terrain in terrains:
        per_label = {label: [] for label in labels}
        for seed in seeds:
            done += 1
            print(f"[fig4] {terrain}, seed {seed} ({done}/{len(jobs)}): {len(modes)} robots, {seconds:.0f} s", flush=True)
            rec = run_replay(locomotion, times, np.broadcast_to(series, (len(modes), *series.shape)), modes, policies,
                             terrain, seconds, seed, threads, "fig4")
            for label, i in zip(labels, order):
                summary = profiles.summarise(rec, i)
                per_label[label].append({**gait_figures(rec, i, rec.live()[i]), "falls": summary["falls"],
                                         "fell_at_s": summary["fell_at_s"]})
            if seed == seeds[0]:
                # The command from the script: a robot that fell replays it again from its respawn.
                shown = times <= seconds + 1e-9
                result["timeline"][terrain] = {"t": rec.t, "command_t": times[shown], "command": series[shown],
                                               "fell_at": rec.fell_at[order],
                                               "chosen": rec.commanded_gait[order[:len(policies)]],
                                               "contact": rec.foot_contact[order[:len(policies)]], "labels": labels}
            elapsed = time.perf_counter() - start
            print(f"[fig4]   done; {elapsed:.0f} s so far, about {elapsed / done * (len(jobs) - done):.0f} s left",
                  flush=True)
        result["per_seed"][terrain] = per_label
        result["ours"][terrain] = {label: mean_over_runs(runs) for label, runs in per_label.items()}
    return result


def authors_fig4(paper_data: Path) -> dict[str, dict]:
    """The authors' Figure 4 files found in ``paper_data`` (data_fig4_<run>_<terrain>.csv):
    "<terrain>: <run> (authors)" -> profiles.authors_figures, their gait usage, the stand share at
    zero command, and their gait timeline (our ids). Their MWE is |W_ext| (never negative)."""
    table = {}
    for path in sorted(Path(paper_data).glob("data_fig4_*_*.csv")):
        match = re.fullmatch(r"data_fig4_(.+)_([a-z]+)\.csv", path.name)
        if not match or match[1] not in AUTHORS_RUNS or match[2] not in AUTHORS_TERRAINS:
            continue
        d = profiles.read_columns(path)
        ids = d["gait_id"].astype(int)
        known = np.isin(ids, list(AUTHORS_GAIT_IDS))
        ours = np.array([AUTHORS_GAIT_IDS.get(g, -1) for g in ids])
        still = still_rows(np.stack([d["vel_cmd_x"], d["vel_cmd_y"], d["vel_cmd_yaw"]], axis=1))
        figures = profiles.authors_figures(d)
        figures["external_work_abs"] = figures.pop("external_work")
        figures.update(usage_pct=gait_usage_pct(ours[known]).tolist(), runs=1,
                       stand_at_zero_pct=float(100 * (ids[still & known] == 0).mean()) if (still & known).any() else float("nan"),
                       terrain=AUTHORS_TERRAINS[match[2]], file=path.name,
                       timeline={"t": d["time"], "gait": np.where(known, ours, np.nan)})
        table[f"{AUTHORS_TERRAINS[match[2]]}: {AUTHORS_RUNS[match[1]]} (authors)"] = figures
    return table


# --- Figure 5 -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepConfig:
    speeds: int = 31
    top_speed: float = 2.5        # [m/s] Figure 4's top speed and π_L's run range (commands.WIDE_COMMANDS)
    robots_per_speed: int = 1
    settle_s: float = 2.0         # ramp (RAMP_S) and settling, not measured
    measure_s: float = 10.0       # 1000 ticks: the paper's "1000 samples" per speed


def fig5(locomotion, policies: list[GaitPolicy], terrains, seeds, threads: int, cfg: SweepConfig) -> dict:
    speeds = np.linspace(0.0, cfg.top_speed, cfg.speeds)
    runs = [*(f"π_G {p.name}" for p in policies), *(f"{NAMES[g]} held" for g in FIG5_REFERENCE_GAITS)]
    block = cfg.speeds * cfg.robots_per_speed
    modes = np.array([*([LEARNED] * block * len(policies)), *np.repeat(FIG5_REFERENCE_GAITS, block)])
    robot_speeds = np.tile(np.repeat(speeds, cfg.robots_per_speed), len(runs))
    seconds = cfg.settle_s + cfg.measure_s
    times, series = sweep_command(robot_speeds, seconds, C.CONTROL_DT)
    result = {"speeds": speeds.tolist(), "config": cfg.__dict__, "seeds": list(seeds), "terrains": {}}
    jobs, done, start = len(terrains) * len(seeds), 0, time.perf_counter()
    for terrain in terrains:
        per_run = {run: [[] for _ in speeds] for run in runs}
        for seed in seeds:
            done += 1
            print(f"[fig5] {terrain}, seed {seed} ({done}/{jobs}): {len(modes)} robots, {seconds:.0f} s", flush=True)
            rec = run_replay(locomotion, times, series, modes, policies, resolve_terrain(terrain), seconds, seed,
                             threads, "fig5")
            window = rec.live() & (rec.t >= cfg.settle_s - 1e-9)[None, :]
            for i in range(len(modes)):
                run, k = runs[i // block], (i % block) // cfg.robots_per_speed
                fell = bool(rec.fell_at[i] < len(rec.t))
                per_run[run][k].append({**gait_figures(rec, i, window[i]), "falls": int(fell),
                                        "fell_at_s": float(rec.t[rec.fell_at[i]]) if fell else None})
            elapsed = time.perf_counter() - start
            print(f"[fig5]   done; {elapsed:.0f} s so far, about {elapsed / done * (jobs - done):.0f} s left", flush=True)
        table = {run: [mean_over_runs(cells) for cells in per_run[run]] for run in runs}
        result["terrains"][terrain] = {"runs": table, **sweep_summary(speeds, table)}
    return result


def sweep_summary(speeds: np.ndarray, table: dict[str, list[dict]]) -> dict:
    """λ^CoT (trot and run held), and per π_G its transition phases, the first speed where trot
    has under half the ticks, and the correlation of the metrics and the mean gait id (Fig. 5b)."""
    column = lambda run, key: np.array([cell[key] for cell in table[run]], dtype=float)  # noqa: E731
    held = {f"{NAMES[g]} held" for g in FIG5_REFERENCE_GAITS}
    lam = (cot_optimal_speed(speeds, column("trot held", "cot"), column("run held", "cot"))
           if held <= set(table) else None)
    summary = {"cot_optimal_speed": lam, "policies": {}}
    for run in table:
        if run in held:
            continue
        usage = np.array([cell["usage_pct"] for cell in table[run]], dtype=float)
        names, matrix = correlation_matrix({key: column(run, key) for key in FIG5_METRICS})
        mask = transition_speeds(usage)
        summary["policies"][run] = {
            "transition_speeds": mask.tolist(), "transition_phases": transition_phases(speeds, mask),
            "leaves_trot_at": leaves_trot_at(speeds, usage[:, TROT]),
            "correlation": {"names": names, "matrix": matrix.tolist()},
        }
    return summary


def resolve_terrain(name: str) -> str:
    return TERRAIN_ALIASES.get(name, name)
