"""Training curves of several runs side by side, from their TensorBoard logs.

    python -m lta_policies.curves RUN_DIR [RUN_DIR ...] [--label NAME ...] [--window 50] -o curves.png

Plots mean reward, mean episode length and the fall rate per iteration (a 20-iteration moving
mean over rsl_rl's own 100-episode window) and writes the same series as CSV beside the plot
(``curves.csv``). For each run it prints the means over the last ``--window`` iterations, the
figures a reader compares between runs.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

SERIES = {"Train/mean_reward": "mean reward", "Train/mean_episode_length": "mean episode length [ticks]",
          "/episode/fall_rate": "fall rate"}


def read_run(run_dir: Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """{tag: (iterations, values)} of the SERIES tags in run_dir's event files."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    if not any(run_dir.glob("events.out.tfevents.*")):
        raise SystemExit(f"curves: no TensorBoard event file in {run_dir}")
    events = EventAccumulator(str(run_dir), size_guidance={"scalars": 0})
    events.Reload()
    out = {}
    for tag in SERIES:
        if tag in events.Tags()["scalars"]:
            points = events.Scalars(tag)
            out[tag] = (np.array([p.step for p in points]), np.array([p.value for p in points]))
    return out


def moving_mean(values: np.ndarray, width: int) -> np.ndarray:
    kernel = np.ones(min(width, len(values))) / min(width, len(values))
    return np.convolve(values, kernel, mode="valid")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lta_policies.curves", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (runs/<name>/)")
    parser.add_argument("--label", action="append", help="a name per run, in order (default: the folder names)")
    parser.add_argument("--window", type=int, default=50, help="iterations averaged for the summary (default: 50)")
    parser.add_argument("-o", "--out", type=Path, required=True, help="the plot (.png); the CSV goes beside it")
    args = parser.parse_args(argv)
    labels = args.label or [r.name for r in args.runs]
    if len(labels) != len(args.runs):
        parser.error(f"{len(args.runs)} runs but {len(labels)} --label")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = [read_run(r) for r in args.runs]
    fig, axes = plt.subplots(1, len(SERIES), figsize=(5 * len(SERIES), 3.6))
    rows = []
    for label, series in zip(labels, data):
        for ax, (tag, name) in zip(axes, SERIES.items()):
            if tag not in series:
                continue
            steps, values = series[tag]
            smooth = moving_mean(values, 20)
            ax.plot(steps[len(steps) - len(smooth):], smooth, label=label)
            ax.set_title(name)
            ax.set_xlabel("iteration")
            rows += [{"run": label, "series": tag, "iteration": int(s), "value": f"{v:.5g}"}
                     for s, v in zip(steps, values)]
        summary = ", ".join(f"{SERIES[t]} {series[t][1][-args.window:].mean():.3f}" for t in SERIES if t in series)
        print(f"{label}: last {args.window} iterations: {summary}")
    axes[0].legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    with open(args.out.with_suffix(".csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["run", "series", "iteration", "value"])
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out} and {args.out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
