"""Physics throughput of MujocoBackend: ``python -m lta_sim.benchmark [--help]``.

Each case steps robots under the same squatting joint targets (all legs bending and
stretching around the nominal pose once a second, the feet on the ground) and reports physics
steps per second summed over robots, and that rate as a ratio to a bare ``mujoco.mj_step``
Python loop on the same model, measured in the same run.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from lta_core import constants as C
from lta_sim.backend import MujocoBackend
from lta_sim.model import CONTACT_SETS, build_model, model_index, set_pd_gains
from lta_sim.terrain import TERRAINS, Terrain, make_terrain

SQUAT_AMPLITUDE = np.tile([0.0, 0.15, -0.3], C.NUM_LEGS)    # thigh and calf [rad]
SQUAT_FREQUENCY = 1.0                                      # [Hz]
# Stiffer than the paper's gains: under KP = 25 the nominal pose barely holds still, and any
# open-loop motion topples the robot, which would time robots lying on the floor.
BENCH_KP = 60.0
BENCH_KD = 1.5


def squat_targets(t: float) -> np.ndarray:
    """(12,) joint targets at time t [s]."""
    return C.NOMINAL_Q + SQUAT_AMPLITUDE * np.sin(2 * np.pi * SQUAT_FREQUENCY * t)


def bare_loop_rate(model: mujoco.MjModel, terrain: Terrain, seconds: float) -> float:
    """Steps/s of a plain Python mj_step loop, one robot, targets changed every control tick."""
    set_pd_gains(model, BENCH_KP, BENCH_KD)
    data = mujoco.MjData(model)
    data.qpos[2] = terrain.height(0.0, 0.0) + C.NOMINAL_BASE_HEIGHT
    data.qpos[3] = 1.0
    data.qpos[model_index(model).joint_qpos] = C.NOMINAL_Q
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        data.ctrl[:] = squat_targets(data.time)
        for _ in range(C.CONTROL_DECIMATION):
            mujoco.mj_step(model, data)
        steps += C.CONTROL_DECIMATION
    return steps / (time.perf_counter() - start)


def backend_rate(backend: MujocoBackend, seconds: float) -> float:
    """Physics steps/s of ``backend.step``, summed over its robots."""
    backend.reset()
    ticks, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        q = np.broadcast_to(squat_targets(ticks * backend.control_dt), (backend.num_envs, 12))
        backend.step(q, kp=BENCH_KP, kd=BENCH_KD)
        ticks += 1
    return ticks * backend.num_envs * backend.decimation / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m lta_sim.benchmark", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=2.0, help="duration of each case")
    parser.add_argument("--terrain", default="flat", choices=TERRAINS)
    parser.add_argument("--contacts", default="feet_trunk", choices=CONTACT_SETS)
    parser.add_argument("--batches", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args(argv)

    terrain = make_terrain(args.terrain)
    bare = bare_loop_rate(build_model(terrain, contacts=args.contacts), terrain, args.seconds)
    print(f"terrain {args.terrain}, contacts {args.contacts}, physics dt {C.PHYSICS_DT} s, "
          f"{C.CONTROL_DECIMATION} physics steps per control step")
    print(f"{'case':<28}{'steps/s':>12}{'x bare loop':>14}")
    print(f"{'bare mj_step loop, 1 robot':<28}{bare:>12,.0f}{1.0:>14.2f}")
    cases = [(1, 1)] + [(n, t) for n in args.batches for t in args.threads]
    for num_envs, threads in cases:
        backend = MujocoBackend(num_envs=num_envs, terrain=args.terrain, threads=threads,
                                contacts=args.contacts)
        rate = backend_rate(backend, args.seconds)
        backend.close()
        label = f"backend N={num_envs}, {threads} thread{'s' if threads > 1 else ''}"
        print(f"{label:<28}{rate:>12,.0f}{rate / bare:>14.2f}")


if __name__ == "__main__":
    main()
