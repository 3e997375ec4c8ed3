"""Offline analysis of an LTA recording: the paper's metrics, gait usage and plots.

    python -m lta_bringup.analyze RUN.mcap [-o DIR] [--no-plots] [--video]

Reads /lta/sim/ground_truth, /lta/sensor_state and /lta/gait_reference, pairs them by header
stamp (the velocity command of a tick is the one its GaitReference was built for, which π_L
saw), and computes with the metrics core (lta_policies.metrics): velocity error, contact
error (actual vs reference contacts), stability error, CoT, torque saturation tau_%, external work
W_ext per gait cycle, falls, distance and gait usage. With -o it writes metrics.json and PNG plots:
velocity tracking, gait timeline, reference vs actual contact diagram, and metric heat strips;
with --video also run.mp4, rendered headless from the recorded ground truth.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lta_bgs.gaits import NAMES
from lta_policies import metrics
from lta_core import constants as C, topics
from lta_core.rotations import quat_to_matrix

TOPICS = (topics.GROUND_TRUTH, topics.SENSOR_STATE, topics.GAIT_REFERENCE)


@dataclass
class Recording:
    """Per-tick arrays of a run, on the ground-truth ticks that have a sensor sample and a reference."""

    t: np.ndarray
    position: np.ndarray        # (T, 3) world
    v_body: np.ndarray          # (T, 3)
    v_world: np.ndarray         # (T, 3)
    omega: np.ndarray           # (T, 3) body
    gravity_body: np.ndarray    # (T, 3)
    height: np.ndarray          # (T,)
    contact: np.ndarray         # (T, 4) true contacts
    fallen: np.ndarray          # (T,)
    tau: np.ndarray             # (T, 12)
    q_dot: np.ndarray           # (T, 12)
    contact_ref: np.ndarray     # (T, 4)
    phase: np.ndarray           # (T, 4)
    gait: np.ndarray            # (T,)
    v_cmd: np.ndarray           # (T, 3) the tick's command, as the scheduler took it (GaitReference)
    qpos: np.ndarray            # (T, nq) MuJoCo qpos, for the video
    terrain: str


def vec(v) -> list[float]:
    return [v.x, v.y, v.z]


def read_recording(path: Path) -> Recording:
    from lta_bringup.bag import RecordStream
    from lta_core.ros.conversions import seconds

    by_topic: dict[str, dict[float, object]] = {t: {} for t in TOPICS}
    for channel, _, msg in RecordStream(path).decoded(set(TOPICS)):
        if msg is not None:
            by_topic[channel.topic][seconds(msg.header.stamp)] = msg
    ticks = sorted(set.intersection(*(set(v) for v in by_topic.values())))
    if not ticks:
        raise ValueError(f"{path}: no tick has ground truth, sensor state and gait reference together")
    truth = [by_topic[TOPICS[0]][t] for t in ticks]
    sensor = [by_topic[TOPICS[1]][t] for t in ticks]
    ref = [by_topic[TOPICS[2]][t] for t in ticks]
    return Recording(
        t=np.array(ticks),
        position=np.array([vec(m.base_pose.position) for m in truth]),
        v_body=np.array([vec(m.base_linear_velocity_body) for m in truth]),
        v_world=np.array([vec(m.base_twist.linear) for m in truth]),
        omega=np.array([vec(m.base_twist.angular) for m in truth]),
        gravity_body=quat_to_matrix(np.array([[m.base_pose.orientation.w, m.base_pose.orientation.x,
                                                m.base_pose.orientation.y, m.base_pose.orientation.z]
                                               for m in truth]))[:, 2, :],
        height=np.array([m.base_height for m in truth]),
        contact=np.array([list(m.foot_contact) for m in truth], dtype=bool),
        fallen=np.array([m.fallen for m in truth]),
        tau=np.array([list(m.tau) for m in sensor]),
        q_dot=np.array([list(m.q_dot) for m in sensor]),
        contact_ref=np.array([list(m.contact_ref) for m in ref], dtype=bool),
        phase=np.array([list(m.phase) for m in ref]),
        gait=np.array([m.gait for m in ref]),
        v_cmd=np.array([list(m.velocity_command) for m in ref]),
        qpos=np.array([list(m.qpos) for m in truth]),
        terrain=truth[0].terrain or "flat",
    )


def compute_metrics(rec: Recording) -> dict:
    """The metrics table of a run (time averages over its ticks; CoT over ticks with |v_cmd| > 0)."""
    vel_err = metrics.velocity_error(rec.v_body, rec.omega[:, 2], rec.v_cmd)
    cot = metrics.cost_of_transport(rec.tau, rec.q_dot, rec.v_cmd)
    work = metrics.ExternalWork(1)
    kinetic, potential = metrics.mechanical_energy(C.TOTAL_MASS, C.TRUNK_INERTIA, rec.v_world, rec.omega, rec.height)
    restart = np.r_[False, np.diff(rec.phase[:, 0]) < 0]  # the leading leg's phase wrapped
    w_ext = np.array([work.update(kinetic[i:i + 1], potential[i:i + 1], restart[i:i + 1])[0]
                      for i in range(len(rec.t))])
    gait_ids, counts = np.unique(rec.gait, return_counts=True)
    falls = int(np.sum(np.diff(rec.fallen.astype(int)) == 1) + int(rec.fallen[0]))
    series = {
        "velocity_error": vel_err,
        "contact_error": metrics.contact_error(rec.contact, rec.contact_ref),
        "stability_error": metrics.stability_error(rec.gravity_body),
        "cost_of_transport": cot,
        "torque_saturation": metrics.torque_saturation(rec.tau),
        "external_work": w_ext,
    }
    table = {name: float(np.nanmean(values)) if np.isfinite(values).any() else None
             for name, values in series.items()}
    table.update({
        "duration_s": float(rec.t[-1] - rec.t[0]),
        "distance_m": float(np.linalg.norm(np.diff(rec.position[:, :2], axis=0), axis=1).sum()),
        "falls": falls,
        "gait_usage_pct": {NAMES[g]: float(100 * c / len(rec.gait)) for g, c in zip(gait_ids, counts)},
    })
    return {"table": table, "series": series}


def format_table(table: dict) -> str:
    lines = [f"duration {table['duration_s']:.1f} s, distance {table['distance_m']:.2f} m, falls {table['falls']}"]
    for name in ("velocity_error", "contact_error", "stability_error", "cost_of_transport",
                 "torque_saturation", "external_work"):
        value = table[name]
        lines.append(f"  {name:<18} {'n/a' if value is None else f'{value:.4f}'}")
    usage = ", ".join(f"{g} {p:.0f} %" for g, p in sorted(table["gait_usage_pct"].items(), key=lambda i: -i[1]))
    lines.append(f"  gait usage         {usage}")
    return "\n".join(lines)


def plot(rec: Recording, series: dict, out_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec.t - rec.t[0]
    files = []
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 6))
    for ax, i, label in zip(axes, (0, 1, 2), ("v_x [m/s]", "v_y [m/s]", "ω_z [rad/s]")):
        actual = rec.omega[:, 2] if i == 2 else rec.v_body[:, i]
        ax.plot(t, rec.v_cmd[:, i], label="command")
        ax.plot(t, actual, label="actual", alpha=0.8)
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right")
    axes[-1].set_xlabel("time [s]")
    files.append(_save(fig, out_dir / "velocity_tracking.png"))

    fig, ax = plt.subplots(figsize=(10, 2.5))
    ax.step(t, rec.gait, where="post")
    ax.set_yticks(range(len(NAMES)), NAMES)
    ax.set_xlabel("time [s]")
    ax.set_title("gait timeline")
    files.append(_save(fig, out_dir / "gait_timeline.png"))

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 4))
    for ax, contacts, title in zip(axes, (rec.contact_ref, rec.contact), ("reference contacts", "actual contacts")):
        ax.imshow(contacts.T, aspect="auto", interpolation="nearest", cmap="Greys",
                  extent=(t[0], t[-1], C.NUM_LEGS - 0.5, -0.5))
        ax.set_yticks(range(C.NUM_LEGS), C.LEG_NAMES)
        ax.set_title(title)
    axes[-1].set_xlabel("time [s]")
    files.append(_save(fig, out_dir / "contact_diagram.png"))

    names = ("cost_of_transport", "torque_saturation", "external_work", "contact_error")
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(10, 4))
    for ax, name in zip(axes, names):
        ax.imshow(np.nan_to_num(series[name])[None], aspect="auto", cmap="viridis", extent=(t[0], t[-1], 0, 1))
        ax.set_yticks([])
        ax.set_ylabel(name, rotation=0, ha="right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    files.append(_save(fig, out_dir / "metric_strips.png"))
    return files


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    # Headless rendering for --video: MuJoCo reads this when it is first imported (by video.py).
    os.environ.setdefault("MUJOCO_GL", "osmesa")
    parser = argparse.ArgumentParser(prog="python -m lta_bringup.analyze", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("recording", type=Path, help="an MCAP written by the LTA recorder")
    parser.add_argument("-o", "--out-dir", type=Path, help="write metrics.json and the plots here")
    parser.add_argument("--no-plots", action="store_true", help="with -o: write only metrics.json")
    parser.add_argument("--video", action="store_true",
                        help="with -o: also render run.mp4 headless from the ground truth (needs libosmesa6)")
    parser.add_argument("--terrain-seed", type=int, default=0,
                        help="seed of the recorded terrain, for the video of a rough-terrain run (default: 0)")
    args = parser.parse_args(argv)
    if not args.recording.is_file():
        parser.error(f"no such file: {args.recording}")
    if args.video:
        from lta_bringup.video import osmesa_problem

        if not args.out_dir:
            parser.error("--video needs -o DIR")
        if problem := osmesa_problem():
            parser.error(problem)
    try:
        rec = read_recording(args.recording)
    except ValueError as error:
        parser.exit(1, f"error: {error}\n")
    result = compute_metrics(rec)
    print(format_table(result["table"]))
    if args.out_dir:
        args.out_dir.mkdir(parents=True, exist_ok=True)
        (args.out_dir / "metrics.json").write_text(json.dumps(result["table"], indent=2))
        if not args.no_plots:
            for path in plot(rec, result["series"], args.out_dir):
                print(f"wrote {path}")
        if args.video:
            from lta_bringup.video import render_video

            if rec.qpos.shape[1] == 0:
                parser.exit(1, f"error: {args.recording} holds no qpos in its ground truth: nothing to render\n")
            video = render_video(rec.qpos, rec.t, rec.terrain, args.out_dir / "run.mp4", args.terrain_seed)
            print(f"wrote {video}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
