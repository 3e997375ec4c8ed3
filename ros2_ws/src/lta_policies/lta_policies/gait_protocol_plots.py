"""The plots of π_G's protocols (lta_policies.gait_protocols), matplotlib, written as PNG.

- ``radar``: Figure 4's radar, one per terrain: CoT, τ_%, |W_ext| and contact error of each run,
  normalised to the best performer (``gait_protocols.radar_scores``: 1 = the best).
- ``timeline``: Figure 4's time series, one column per terrain: the command, the gait each π_G
  asked for (first seed) beside the authors' π_G, and the foot contacts of the first π_G.
- ``usage``: Figure 5's gait usage per speed, one panel per π_G and terrain, transition phases shaded.
- ``metrics``: Figure 5's metrics per speed, one panel per metric and terrain.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lta_bgs.gaits import NAMES, NUM_GAITS
from lta_policies.gait_protocols import FIG5_METRICS, METRIC_LABELS, RADAR_METRICS, radar_scores
from lta_core import constants as C

GAIT_COLOURS = ("#7f7f7f", "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
TRANSITION_COLOUR = "magenta"
RADAR_LABELS = {"cot": "CoT", "torque_saturation": "τ_%", "external_work_abs": "|W_ext|", "contact_error_pct": "c_err"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def radar(result: dict, path: Path) -> None:
    plt = _pyplot()
    terrains = list(result["ours"])
    angles = np.linspace(0, 2 * np.pi, len(RADAR_METRICS), endpoint=False)
    fig, axes = plt.subplots(1, len(terrains), subplot_kw={"projection": "polar"}, squeeze=False,
                             figsize=(7.0 * len(terrains), 5.4))
    for ax, terrain in zip(axes[0], terrains):
        runs = result["ours"][terrain]
        scores = radar_scores(runs)
        for label, score in scores.items():
            values = np.array([score[m] for m in RADAR_METRICS])
            if not np.isfinite(values).any():
                continue
            values = np.append(np.nan_to_num(values), np.nan_to_num(values[0]))
            learned = label.startswith("π_G")
            falls = runs[label]["falls"]
            ax.plot(np.append(angles, angles[0]), values, lw=2.2 if learned else 1.0, ls="-" if learned else "--",
                    label=f"{label}{f' ({falls} fell)' if falls else ''}")
        ax.set_xticks(angles)
        ax.set_xticklabels([RADAR_LABELS[m] for m in RADAR_METRICS])
        ax.set_ylim(0, 1.05)
        ax.set_rlabel_position(22.5)
        ax.set_title(f"{terrain}: relative performance (1 = best)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.08, 1.05), fontsize=7)
    fig.suptitle("Figure 4 radar: each metric normalised to the best performer")
    fig.tight_layout()
    _save(fig, path)


def timeline(result: dict, path: Path) -> None:
    plt = _pyplot()
    terrains = list(result["timeline"])
    fig, axes = plt.subplots(3, len(terrains), sharex=True, squeeze=False, figsize=(7 * len(terrains), 7.5),
                             gridspec_kw={"height_ratios": [1.0, 1.4, 0.8]})
    for col, terrain in enumerate(terrains):
        line = result["timeline"][terrain]
        t, v = line["t"], line["command"]
        axes[0, col].step(line["command_t"], v[:, 0], where="post", label="v_x cmd [m/s]")
        axes[0, col].step(line["command_t"], v[:, 2], where="post", label="ω_z cmd [rad/s]")
        axes[0, col].set_title(f"{terrain}, seed {result['seeds'][0]}")
        axes[0, col].legend(loc="upper right", fontsize=7)
        for p, chosen in enumerate(line["chosen"]):
            end = line["fell_at"][p]
            label = line["labels"][p] + (f", fell at {t[end]:.2f} s" if end < len(t) else "")
            axes[1, col].step(t[:end], chosen[:end], where="post", lw=1.2, label=label)
        for label, authors in result["authors"].items():
            if authors["terrain"] == terrain and "π_G" in label:
                axes[1, col].step(authors["timeline"]["t"], authors["timeline"]["gait"] + 0.15, where="post", lw=0.8,
                                  alpha=0.7, label=label)
        axes[1, col].set_yticks(range(NUM_GAITS))
        axes[1, col].set_yticklabels(NAMES)
        axes[1, col].legend(loc="upper right", fontsize=7)
        if len(line["contact"]):
            end = line["fell_at"][0]
            axes[2, col].imshow(line["contact"][0][:end].T, aspect="auto", interpolation="nearest", cmap="Greys",
                                extent=(t[0], t[end - 1] if end else t[0], C.NUM_LEGS - 0.5, -0.5))
            axes[2, col].set_yticks(range(C.NUM_LEGS))
            axes[2, col].set_yticklabels(C.LEG_NAMES)
            axes[2, col].set_title(f"foot contacts, {line['labels'][0]}", fontsize=9)
        axes[2, col].set_xlabel("time [s]")
        axes[2, col].set_xlim(0.0, t[-1])
    fig.suptitle("Figure 4: the command and the gait π_G chose")
    fig.tight_layout()
    _save(fig, path)


def _shade_transitions(ax, speeds: np.ndarray, in_transition) -> None:
    half = 0.5 * (speeds[1] - speeds[0]) if len(speeds) > 1 else 0.05
    for speed, flag in zip(speeds, in_transition):
        if flag:
            ax.axvspan(speed - half, speed + half, color=TRANSITION_COLOUR, alpha=0.15, lw=0)


def usage(result: dict, path: Path) -> None:
    plt = _pyplot()
    speeds = np.asarray(result["speeds"])
    terrains = list(result["terrains"])
    policies = list(result["terrains"][terrains[0]]["policies"])
    width = 0.9 * (speeds[1] - speeds[0]) if len(speeds) > 1 else 0.1
    fig, axes = plt.subplots(len(policies), len(terrains), sharex=True, sharey=True, squeeze=False,
                             figsize=(6.5 * len(terrains), 2.6 * len(policies) + 0.8))
    for col, terrain in enumerate(terrains):
        t = result["terrains"][terrain]
        for row, run in enumerate(policies):
            ax = axes[row, col]
            table = np.nan_to_num(np.array([cell["usage_pct"] for cell in t["runs"][run]], dtype=float))
            bottom = np.zeros(len(speeds))
            for g in range(NUM_GAITS):
                if table[:, g].any():
                    ax.bar(speeds, table[:, g], width, bottom=bottom, color=GAIT_COLOURS[g], label=NAMES[g])
                bottom += table[:, g]
            _shade_transitions(ax, speeds, t["policies"][run]["transition_speeds"])
            ax.axhline(75, color="k", lw=0.6, ls=":")
            if t["cot_optimal_speed"] is not None:
                ax.axvline(t["cot_optimal_speed"], color="k", lw=1.0, ls="--", label="λ^CoT")
            ax.set_title(f"{terrain}: {run}", fontsize=9)
            ax.set_ylabel("gait usage %")
            ax.legend(loc="upper left", fontsize=6, ncol=3)
        axes[-1, col].set_xlabel("v_x command [m/s]")
    fig.suptitle("Figure 5a: gait usage per speed (shaded: transition phase, no gait above 75 %)")
    fig.tight_layout()
    _save(fig, path)


def metrics(result: dict, path: Path) -> None:
    plt = _pyplot()
    speeds = np.asarray(result["speeds"])
    terrains = list(result["terrains"])
    fig, axes = plt.subplots(len(FIG5_METRICS), len(terrains), sharex=True, squeeze=False,
                             figsize=(6.5 * len(terrains), 2.0 * len(FIG5_METRICS) + 0.8))
    for col, terrain in enumerate(terrains):
        t = result["terrains"][terrain]
        first = next(iter(t["policies"]), None)
        for row, metric in enumerate(FIG5_METRICS):
            ax = axes[row, col]
            for run, cells in t["runs"].items():
                learned = run in t["policies"]
                ax.plot(speeds, [cell[metric] for cell in cells], lw=1.6 if learned else 1.0,
                        ls="-" if learned else "--", marker="." if learned else None, label=run)
            if first is not None:
                _shade_transitions(ax, speeds, t["policies"][first]["transition_speeds"])
            ax.set_ylabel(METRIC_LABELS[metric], fontsize=8)
        axes[0, col].set_title(f"{terrain} (shaded: {first}'s transition phases)" if first else terrain, fontsize=9)
        axes[0, col].legend(loc="upper right", fontsize=6)
        axes[-1, col].set_xlabel("v_x command [m/s]")
    fig.suptitle("Figure 5: the metrics per speed")
    fig.tight_layout()
    _save(fig, path)
