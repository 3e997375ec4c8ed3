"""Per-tick cost of the gait scheduler core: ``python -m lta_bgs.benchmark``.

Robots get random commands and a random gait each second, so transitions and the foothold
updates are part of the cost.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from lta_core import constants

from lta_bgs.gaits import NUM_GAITS
from lta_bgs.scheduler import GaitScheduler


def time_per_tick(num_envs: int, ticks: int, seed: int = 0) -> float:
    """Mean wall time of one ``step`` for ``num_envs`` robots [s]."""
    rng = np.random.default_rng(seed)
    scheduler = GaitScheduler(num_envs, constants.CONTROL_DT)
    v_cmd = rng.uniform(-1.0, 1.0, (ticks, num_envs, 3))
    # A new random gait every second, as in the paper's Figure 3a experiments.
    hold = int(round(1.0 / constants.CONTROL_DT))
    gaits = rng.integers(0, NUM_GAITS, (ticks // hold + 1, num_envs)).repeat(hold, axis=0)
    omega = np.zeros((num_envs, 3))
    height = np.full(num_envs, constants.NOMINAL_BASE_HEIGHT)
    start = time.perf_counter()
    for k in range(ticks):
        scheduler.step(v_cmd[k], gaits[k], v_cmd[k], omega, height)
    return (time.perf_counter() - start) / ticks


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m lta_bgs.benchmark", description=__doc__)
    parser.add_argument("--ticks", type=int, default=2000, help="ticks per run (default 2000)")
    parser.add_argument("--envs", default="1,256", help="comma-separated batch sizes")
    args = parser.parse_args(argv)
    for n in (int(x) for x in args.envs.split(",")):
        seconds = time_per_tick(n, args.ticks)
        print(f"N={n:4d}: {seconds * 1e6:8.1f} us/tick, {seconds * 1e6 / n:7.2f} us per robot-tick")


if __name__ == "__main__":
    main()
