"""Draw the scheduler's reference contact schedule: one bar diagram per gait, and a transition.

    python -m lta_bgs.plot --gaits trot,run,bound -o gaits.png
    python -m lta_bgs.plot --gaits all --transition trot:run --speed 1.5 -o gaits.png

Each panel has one row per leg (FL, FR, RL, RR from the top); a filled bar is stance
(c_ref = 1). The transition panel holds the first gait for --duration, then requests the second;
the shaded band is where the scheduler reports kappa (in transition).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from lta_core import constants  # noqa: E402

from lta_bgs import transitions  # noqa: E402
from lta_bgs.gaits import DUTY, NAMES, OFFSETS, PERIOD, parse_gait  # noqa: E402
from lta_bgs.scheduler import BGSParams, GaitScheduler  # noqa: E402


def simulate(gait_requests: np.ndarray, speed: float, dt: float, start_gaits: np.ndarray):
    """Run robots from settled ``start_gaits`` (N,) with requests (ticks, N) at ``speed`` m/s.

    Returns contacts (ticks, N, 4) and kappa (ticks, N).
    """
    ticks, n = gait_requests.shape
    scheduler = GaitScheduler(n, dt)
    scheduler.reset(gait=start_gaits)
    v_cmd = np.array([speed, 0.0, 0.0])
    contacts, kappa = np.zeros((ticks, n, 4), dtype=bool), np.zeros((ticks, n), dtype=bool)
    for k in range(ticks):
        out = scheduler.step(v_cmd, gait_requests[k], v_cmd, np.zeros(3),
                             constants.NOMINAL_BASE_HEIGHT)
        contacts[k], kappa[k] = out.contact_ref, out.in_transition
    return contacts, kappa


def _runs(mask: np.ndarray, dt: float) -> list[tuple[float, float]]:
    """(start, width) in seconds of each run of True ticks."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(s * dt, (e - s) * dt) for s, e in zip(starts, stops)]


def _draw_panel(ax, contacts: np.ndarray, dt: float, title: str) -> None:
    for leg in range(constants.NUM_LEGS):
        row = constants.NUM_LEGS - 1 - leg                 # FL at the top
        ax.broken_barh(_runs(contacts[:, leg], dt), (row + 0.15, 0.7), color="tab:blue")
    ax.set_yticks(np.arange(constants.NUM_LEGS) + 0.5, constants.LEG_NAMES[::-1])
    ax.set_ylim(0, constants.NUM_LEGS)
    ax.set_xlim(0, len(contacts) * dt)
    ax.set_title(title, fontsize=9, loc="left")


def _transition_title(g0: int, g1: int, speed: float, dt: float, kappa_ticks: int) -> str:
    froude = float(transitions.froude_number([speed, 0.0], constants.LEG_LENGTH))
    length, delta = map(float, GaitScheduler(1, dt).transition_plan(g0, g1, [speed, 0.0]))
    return (f"transition {NAMES[g0]} -> {NAMES[g1]} at {speed:g} m/s: Fr = {froude:.3f}, "
            f"C = {float(transitions.transition_cycles(froude)):.3f} cycles, B = {length:.0f} "
            f"ticks, delta = {delta:.3f}; kappa (shaded) for {kappa_ticks} ticks "
            f"({kappa_ticks * dt * 1e3:.0f} ms)")


def make_figure(gait_ids: list[int], transition: tuple[int, int] | None, speed: float,
                duration: float, dt: float):
    ticks = int(round(duration / dt))
    ids = np.array(gait_ids, dtype=np.int64)
    panels = len(ids) + (transition is not None)
    fig, axes = plt.subplots(panels, 1, figsize=(10, 1.3 * panels + 0.6), squeeze=False)
    axes = axes[:, 0]
    if len(ids):
        contacts, _ = simulate(np.tile(ids, (ticks, 1)), speed, dt, ids)
        for i, gait in enumerate(ids):
            offsets = " ".join(f"{theta:g}" for theta in OFFSETS[gait])
            _draw_panel(axes[i], contacts[:, i], dt,
                        f"{NAMES[gait]}: T = {PERIOD[gait]:g} s, d = {DUTY[gait]:g}, "
                        f"offsets (FL FR RL RR) {offsets}")
    if transition is not None:
        g0, g1 = transition
        requests = np.where(np.arange(2 * ticks) < ticks, g0, g1)[:, None]
        contacts, kappa = simulate(requests, speed, dt, np.array([g0]))
        ax = axes[-1]
        _draw_panel(ax, contacts[:, 0], dt,
                    _transition_title(g0, g1, speed, dt, int(kappa[:, 0].sum())))
        for start, width in _runs(kappa[:, 0], dt):
            ax.axvspan(start, start + width, color="tab:orange", alpha=0.5, lw=0)
        ax.axvline(ticks * dt, color="k", lw=0.8, ls="--")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def _parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog="python -m lta_bgs.plot",
        description="Draw the BGS reference contact schedule (stance = filled bar) of each leg "
                    "for the given gaits, and optionally one gait transition.")
    parser.add_argument("--gaits", default="all",
                        help=f"comma-separated gait names, or 'all' (default). Known: "
                             f"{', '.join(NAMES)}")
    parser.add_argument("--transition", metavar="FROM:TO",
                        help="also draw a transition, e.g. trot:run")
    parser.add_argument("--speed", type=float, default=0.0,
                        help="commanded forward speed [m/s]; sets the transition's Froude number "
                             "(default 0)")
    parser.add_argument("--duration", type=float, default=1.0,
                        help="seconds per gait panel; the transition panel shows this much of "
                             "each gait (default 1.0)")
    parser.add_argument("--dt", type=float, default=constants.CONTROL_DT,
                        help=f"scheduler tick [s] (default {constants.CONTROL_DT:g})")
    parser.add_argument("-o", "--output", required=True, help="image file to write (e.g. .png)")
    args = parser.parse_args(argv)
    try:
        names = NAMES if args.gaits.strip().lower() == "all" else [
            g for g in args.gaits.split(",") if g.strip()]
        args.gait_ids = [parse_gait(g) for g in names]
        args.transition_ids = None
        if args.transition:
            pair = args.transition.split(":")
            if len(pair) != 2:
                raise ValueError(f"--transition wants FROM:TO, got {args.transition!r}")
            args.transition_ids = (parse_gait(pair[0]), parse_gait(pair[1]))
    except ValueError as error:
        parser.error(str(error))
    if not args.gait_ids and args.transition_ids is None:
        parser.error("nothing to draw: give --gaits or --transition")
    if not (args.duration > 0 and args.dt > 0):
        parser.error("--duration and --dt must be positive")
    limit = BGSParams().max_command[0]
    if abs(args.speed) > limit:
        parser.error(f"--speed {args.speed:g} m/s is beyond the scheduler's limit {limit:g} m/s "
                     "(it would be clamped)")
    return args


def main(argv=None) -> None:
    args = _parse_args(argv)
    fig = make_figure(args.gait_ids, args.transition_ids, args.speed, args.duration, args.dt)
    fig.savefig(args.output, dpi=120)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
