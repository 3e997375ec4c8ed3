"""The paper's Figure 3b protocol, replayed in the batched training env (no ROS).

Figure 3b: each policy follows a sinusoidal v_x and ω_z while the commanded gait switches every
2 s, repeated 5 times on h0 (our ``flat``) and h3; the figure shows cmd_err and the contact error
over time, transition phases shaded green and falls as black triangles. The authors' data file
for 3b was not kept, so the sinusoids' amplitudes and periods are ours, inside Figure 3a's
command ranges. The gaits are Figure 3a's moving gaits in their id order (trot, run, bound, pronk,
limp, amble, hop), one whole cycle. Each repeat is one robot of a batched env: the same command,
its own sensor noise. cmd_err and the contact error are Figure 3a's (lta_policies.fig3a), per tick.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from lta_bgs.gaits import NAMES
from lta_core import constants as C
from lta_policies import metrics
from lta_policies.fig3a import MOVING_GAITS, REPEATS, WARMUP_S, orientation_err
from lta_policies.profiles import Replay, ReplayCommands, replay

TERRAINS = ("flat", "h3")        # Figure 3b: h0 and h3
GAIT_PERIOD_S = 2.0              # Figure 3b: the gait switches every 2 s
GAITS = MOVING_GAITS
SECONDS = GAIT_PERIOD_S * len(GAITS)   # one whole cycle of the gaits
ROBOTS = REPEATS                 # "repeated 5 times": one robot per repeat
# Ours (3b's data is lost): Figure 3a's ranges; periods no multiple of 2 s, so each gait meets other (v_x, ω_z).
VX_MEAN, VX_AMPLITUDE, VX_PERIOD_S = 0.5, 0.5, 7.0
YAW_AMPLITUDE, YAW_PERIOD_S = 0.8, 5.0
SMOOTH_S = 0.2                   # the plot's moving mean (ours): a tick's contact error is 0, 25, ... 100 %
CSV_COLUMNS = ("terrain", "robot", "t", "vx_cmd", "wz_cmd", "vx", "vy", "wz", "gait_cmd", "gait",
               "in_transition", "cmd_err", "contact_error_pct", "fell")


def command_at(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Figure 3b command at the times t (T,) [s]: v_cmd (T, 3) [v_x, v_y, ω_z], gait (T,)."""
    t = np.round(np.asarray(t, dtype=float), 6)   # a tick's time without float drift: slots switch on the tick
    v_cmd = np.zeros((len(t), 3))
    v_cmd[:, 0] = VX_MEAN + VX_AMPLITUDE * np.sin(2 * np.pi * t / VX_PERIOD_S)
    v_cmd[:, 2] = YAW_AMPLITUDE * np.sin(2 * np.pi * t / YAW_PERIOD_S)
    slot = np.floor(t / GAIT_PERIOD_S).astype(int)
    return v_cmd, np.asarray(GAITS)[slot % len(GAITS)]


def replay_commands(seconds: float, robots: int) -> ReplayCommands:
    """The command of every control tick of ``seconds``, the same for each of ``robots``."""
    times = C.CONTROL_DT * np.arange(int(round(seconds / C.CONTROL_DT)) + 1)
    v_cmd, gait = command_at(times)
    return ReplayCommands(times, np.broadcast_to(v_cmd, (robots, *v_cmd.shape)),
                          np.broadcast_to(gait, (robots, len(gait))))


def before_fall(fell_at: np.ndarray, ticks: int) -> np.ndarray:
    """(N, T) the ticks before each robot's first fall (tick ``fell_at``; ``ticks`` = no fall)."""
    return np.arange(ticks)[None, :] < np.asarray(fell_at)[:, None]


def summarise(t: np.ndarray, cmd_err: np.ndarray, contact_error_pct: np.ndarray, in_transition: np.ndarray,
              fell_at: np.ndarray, orientation_error: np.ndarray | None = None) -> dict:
    """One terrain's figures from its per-tick series (N robots, T ticks): falls of N with their
    times, and the mean cmd_err and contact error [%] (and, given, the orientation error) over the
    live ticks (before the robot's fall and after Figure 3a's warm-up), over all of them, in
    transition and settled."""
    ticks = len(t)
    live = before_fall(fell_at, ticks) & (np.asarray(t) >= WARMUP_S)[None, :]
    fell = np.asarray(fell_at) < ticks
    moving = live & in_transition
    settled = live & ~in_transition

    def mean(series: np.ndarray, mask: np.ndarray) -> float:
        return float(series[mask].mean()) if mask.any() else float("nan")

    extra = {} if orientation_error is None else {
        "orientation_err": mean(orientation_error, live),
        "orientation_err_transition": mean(orientation_error, moving),
        "orientation_err_settled": mean(orientation_error, settled)}
    return {"robots": len(fell_at), "falls": int(fell.sum()),
            "fell_at_s": [float(t[k]) for k in np.asarray(fell_at)[fell]],
            "cmd_err": mean(cmd_err, live), "contact_error_pct": mean(contact_error_pct, live),
            "cmd_err_transition": mean(cmd_err, moving),
            "contact_error_pct_transition": mean(contact_error_pct, moving),
            "cmd_err_settled": mean(cmd_err, settled),
            "contact_error_pct_settled": mean(contact_error_pct, settled),
            "transition_share": float(moving.sum() / live.sum()) if live.any() else float("nan"), **extra}


def spans(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(first, last) times of each run of consecutive flagged ticks, in order."""
    edges = np.diff(np.concatenate([[0], np.asarray(flags, dtype=int), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends)]


def live_mean(series: np.ndarray, live: np.ndarray) -> np.ndarray:
    """(T,) the mean over the robots still up at each tick of ``series`` (N, T); NaN where none is."""
    count = live.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, np.where(live, series, 0.0).sum(axis=0) / count, np.nan)


def moving_mean(series: np.ndarray, window: int) -> np.ndarray:
    """(T,) the centred mean of the finite values of ``series`` (T,) within ``window`` ticks; NaN where it is NaN."""
    finite = np.isfinite(series)
    kernel = np.ones(window)
    total = np.convolve(np.where(finite, series, 0.0), kernel, mode="same")
    count = np.convolve(finite.astype(float), kernel, mode="same")
    return np.where(finite, total / np.maximum(count, 1.0), np.nan)


def replays(actor, variant: str, seed: int, threads: int, terrains=TERRAINS, seconds: float | None = None,
            robots: int | None = None) -> dict[str, Replay]:
    """The protocol replayed on each terrain. ``seconds`` and ``robots``: default the whole cycle
    (SECONDS) and ROBOTS; fewer in tests."""
    seconds = SECONDS if seconds is None else seconds
    robots = ROBOTS if robots is None else robots
    return {terrain: replay(actor, variant, terrain, replay_commands(seconds, robots), seconds, seed, threads)
            for terrain in terrains}


def summaries(recs: dict[str, Replay]) -> dict[str, dict]:
    """``summarise`` per terrain, with the orientation error (Figure 3a's ω_B^err, per tick)."""
    return {terrain: summarise(rec.t, metrics.cmd_err(rec.v_actual, rec.v_cmd), 100 * rec.contact_error,
                               rec.in_transition, rec.fell_at, orientation_err(rec.base_rate))
            for terrain, rec in recs.items()}


def run(actor, variant: str, seed: int, threads: int, out_dir: Path, name: str, terrains=TERRAINS,
        seconds: float | None = None, robots: int | None = None) -> dict:
    """Run the protocol on each terrain (``replays``); write ``name``.png (the plot) and .csv (the
    per-tick series) into ``out_dir``; returns the figures per terrain."""
    seconds = SECONDS if seconds is None else seconds
    robots = ROBOTS if robots is None else robots
    recs = replays(actor, variant, seed, threads, terrains, seconds, robots)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_csv(recs, out_dir / f"{name}.csv")
    plot(recs, out_dir / f"{name}.png")
    return {"seconds": seconds, "robots": robots, "parameters": parameters(), "terrains": summaries(recs)}


def parameters() -> dict:
    return {"gait_period_s": GAIT_PERIOD_S, "gaits": [NAMES[g] for g in GAITS],
            "vx": f"{VX_MEAN} + {VX_AMPLITUDE} sin(2 pi t / {VX_PERIOD_S} s) m/s",
            "wz": f"{YAW_AMPLITUDE} sin(2 pi t / {YAW_PERIOD_S} s) rad/s", "warmup_s": WARMUP_S}


def write_csv(recs: dict[str, Replay], path: Path) -> None:
    """Every tick of every robot up to its first fall (that tick included, ``fell`` = 1)."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(CSV_COLUMNS)
        for terrain, rec in recs.items():
            cmd_err = metrics.cmd_err(rec.v_actual, rec.v_cmd)
            for i in range(len(rec.fell_at)):
                for k in range(min(rec.fell_at[i] + 1, len(rec.t))):
                    v, c = rec.v_actual[i, k], rec.v_cmd[i, k]
                    writer.writerow([terrain, i, f"{rec.t[k]:.2f}", f"{c[0]:.4f}", f"{c[2]:.4f}", f"{v[0]:.4f}",
                                     f"{v[1]:.4f}", f"{v[2]:.4f}", NAMES[rec.commanded_gait[i, k]],
                                     NAMES[rec.gait[i, k]], int(rec.in_transition[i, k]), f"{cmd_err[i, k]:.4f}",
                                     f"{100 * rec.contact_error[i, k]:.1f}", int(k == rec.fell_at[i])])


def format_table(result: dict) -> str:
    p = result["parameters"]
    lines = [f"### Figure 3b protocol (ours): v_x = {p['vx']}, ω_z = {p['wz']}, gait switched every "
             f"{p['gait_period_s']:.0f} s ({', '.join(p['gaits'])}), {result['seconds']:.0f} s, "
             f"{result['robots']} robots per terrain", "",
             f"Means over the ticks before a robot's fall, after the first {p['warmup_s']:.0f} s; "
             "cmd_err = |x| + |y| + |yaw| errors, as in Figure 3a.", "",
             "| terrain | falls | fell at [s] | cmd_err | contact error % | in transition: cmd_err / contact % "
             "| settled: cmd_err / contact % | ticks in transition |",
             "|---|---|---|---|---|---|---|---|"]
    for terrain, r in result["terrains"].items():
        fell = ", ".join(f"{s:.2f}" for s in r["fell_at_s"]) or "-"
        lines.append(f"| {terrain} | {r['falls']} of {r['robots']} | {fell} | {r['cmd_err']:.3f} | "
                     f"{r['contact_error_pct']:.1f} | {r['cmd_err_transition']:.3f} / "
                     f"{r['contact_error_pct_transition']:.1f} | {r['cmd_err_settled']:.3f} / "
                     f"{r['contact_error_pct_settled']:.1f} | {100 * r['transition_share']:.0f} % |")
    return "\n".join(lines) + "\n"


def plot(recs: dict[str, Replay], out_png: Path) -> None:
    """Per terrain (a column): commanded and actual v_x and ω_z, cmd_err, contact error; the
    means of the robots still up, transitions shaded green, falls as black triangles (Figure 3b)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, len(recs), sharex=True, squeeze=False, figsize=(6.5 * len(recs), 8),
                             layout="constrained")
    window = max(int(round(SMOOTH_S / C.CONTROL_DT)), 1)
    for col, (terrain, rec) in enumerate(recs.items()):
        live = before_fall(rec.fell_at, len(rec.t))
        v_cmd, _ = command_at(rec.t)
        tracking, err_ax, contact_ax = axes[:, col]
        for axis, label, colour in ((0, "v_x", "C0"), (2, "ω_z", "C1")):
            tracking.plot(rec.t, v_cmd[:, axis], "--", color=colour, lw=1, label=f"{label} cmd")
            tracking.plot(rec.t, live_mean(rec.v_actual[..., axis], live), color=colour, lw=1, label=label)
        for ax, series in ((err_ax, metrics.cmd_err(rec.v_actual, rec.v_cmd)), (contact_ax, 100 * rec.contact_error)):
            mean = live_mean(series, live)
            ax.plot(rec.t, mean, color="0.75", lw=0.5)
            ax.plot(rec.t, moving_mean(mean, window), color="k", lw=1)
        for start, end in spans(rec.t, (rec.in_transition & live).any(axis=0)):
            for ax in axes[:, col]:
                ax.axvspan(start, end, color="green", alpha=0.2, lw=0)
        fallen = rec.fell_at < len(rec.t)
        for ax in axes[:, col] if fallen.any() else ():   # an empty line in axes units upsets the layout
            ax.plot(rec.t[rec.fell_at[fallen]], np.full(fallen.sum(), 0.96), "v", color="k", ms=8,
                    transform=ax.get_xaxis_transform(), clip_on=False)
        for start in np.arange(0.0, rec.t[-1], GAIT_PERIOD_S):   # each gait's name over its slot
            tracking.text(start + 0.05, 1.02, NAMES[command_at([start])[1][0]], fontsize=8,
                          transform=tracking.get_xaxis_transform())
        tracking.set_title(f"{terrain}: {fallen.sum()} of {len(rec.fell_at)} fell", pad=16)
        contact_ax.set_xlabel("time [s]")
    axes[0, 0].set_ylabel("v_x [m/s], ω_z [rad/s]")
    axes[1, 0].set_ylabel("cmd_err")
    axes[2, 0].set_ylabel("contact error [%]")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle("Figure 3b protocol (ours): means of the robots still up\n(errors: grey per tick, black "
                 f"{SMOOTH_S} s moving mean); green: transitions, ▼: falls", fontsize=10)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
