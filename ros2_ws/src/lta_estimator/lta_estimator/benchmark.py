"""Estimator benchmark: estimate against simulator truth, Table 4 noise on sigma.

    python -m lta_estimator.benchmark [--seconds S] [--robots R] [--seed K] [--noise-scale X]
    python -m lta_estimator.benchmark --mcap FILE [--noise-scale X]

Without --mcap it simulates motions the A1 can do without a locomotion policy, R robots each,
in one batched MuJoCo backend:

    stand   the nominal pose held under a stiff PD (HOLD_KP, HOLD_KD);
    push    standing, a random base velocity kick every PUSH_PERIOD s;
    drop    standing, lifted to DROP_HEIGHT every DROP_PERIOD s and let fall;
    sweep   standing, every joint swept sinusoidally (sway, crouch, pitch);
    sag     the nominal pose under the paper's PD (Kp 25, Kd 1): without a policy it sags from
            NOMINAL_BASE_HEIGHT, pitches nose up and, depending on the contact model, settles
            or tips over backward (then it is reset, as every fallen robot is).

Under Kp 25 the A1 without a policy also falls from most pushes, drops and sweeps, hence the
stiffer PD for those.

The backend's push and lift set the base state directly, so the IMU never feels them: a push
is seen only through the stance legs, a lift not at all (the robot is invisibly teleported up,
then falls). A robot that falls is reset, with its estimator.

With --mcap it replays a recording's /lta/sensor_state against /lta/sim/ground_truth (pairs by
header stamp; the estimator restarts at each new ground-truth episode). A recording holds what
the robot measured, so no noise is added unless --noise-scale says so.

Printed per motion, over the ticks where the estimate is valid: velocity RMSE (body frame,
vector norm) beside the RMS of the true velocity for scale, height RMSE over ticks with a
foot on the ground (z_B is undefined in flight), tilt error (angle between the estimated and
true gravity directions, mean and max) and contact accuracy (foot-ticks agreeing with the
simulator's contact).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from lta_estimator.estimator import EstimatorParams, StateEstimator
from lta_estimator.noise import add_sensor_noise
from lta_core.rotations import quat_to_matrix
from lta_core.constants import CONTROL_DT, KD, KP, NOMINAL_Q, NUM_JOINTS
from lta_core.state import SensorData
from lta_core import topics

MOTIONS = ("stand", "push", "drop", "sweep", "sag")
HOLD_KP, HOLD_KD = 40.0, 1.5                         # [N m/rad], [N m s/rad]
PUSH_PERIOD, PUSH_SPEED, PUSH_SPIN = 1.5, 0.5, 1.0   # [s], horizontal [m/s], each axis [rad/s]
DROP_PERIOD, DROP_HEIGHT = 2.0, 0.45                 # [s], base height it falls from [m]
# Joint sweep, amplitude [rad] and frequency [Hz] of hip, thigh and calf: a sideways sway and a
# crouch, the rear legs a little behind (pitch up to ~13 deg). Larger sweeps tip the robot over.
SWEEP_AMPLITUDE = np.array([0.1, 0.25, -0.5])
SWEEP_FREQUENCY = np.array([0.7, 0.5, 0.5])
SWEEP_LEG_PHASE = np.array([0.0, 0.0, 0.25, 0.25]) * np.pi
FIRST_EVENT = 1.0                                    # pushes and drops start after this [s]



@dataclass
class Reference:
    """The truth the estimate is scored against, (N, ...)."""

    v_body: np.ndarray        # (N, 3)
    height: np.ndarray        # (N,)
    gravity_body: np.ndarray  # (N, 3)
    contact: np.ndarray       # (N, 4) bool


class Scores:
    """Error sums per group (motion), accumulated tick by tick."""

    def __init__(self, groups: tuple[str, ...]):
        self.groups = groups
        size = len(groups)
        self.ticks, self.stance_ticks = np.zeros(size), np.zeros(size)
        self.v_sq, self.v_true_sq, self.h_sq = np.zeros(size), np.zeros(size), np.zeros(size)
        self.tilt_sum, self.tilt_max = np.zeros(size), np.zeros(size)
        self.contact_hits = np.zeros(size)
        self.falls = np.zeros(size, dtype=int)

    def add(self, group: np.ndarray, estimate, ref: Reference, mask: np.ndarray) -> None:
        """Score robots where mask (N,) holds; group (N,) is each robot's group index."""
        g, size = group[mask], len(self.groups)

        def total(values):
            return np.bincount(g, weights=values[mask], minlength=size)

        cos = np.sum(estimate.gravity_body * ref.gravity_body, axis=1)
        tilt = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
        stance = ref.contact.any(axis=1)
        self.ticks += total(np.ones(len(mask)))
        self.v_sq += total(np.sum((estimate.v_body - ref.v_body) ** 2, axis=1))
        self.v_true_sq += total(np.sum(ref.v_body**2, axis=1))
        self.stance_ticks += total(stance.astype(float))
        self.h_sq += total(np.where(stance, (estimate.base_height - ref.height) ** 2, 0.0))
        self.tilt_sum += total(tilt)
        np.maximum.at(self.tilt_max, g, tilt[mask])
        self.contact_hits += total(np.mean(estimate.contact == ref.contact, axis=1))

    def table(self) -> str:
        head = (f"{'motion':<10}{'ticks':>7}{'v RMSE':>9}{'|v| RMS':>9}{'z RMSE':>9}"
                f"{'tilt mean':>11}{'tilt max':>10}{'contact':>9}{'falls':>7}")
        units = f"{'':<17}{'[m/s]':>9}{'[m/s]':>9}{'[m]':>9}{'[deg]':>11}{'[deg]':>10}{'[%]':>9}"
        rows = [head, units]
        for i, name in enumerate(self.groups):
            n, ns = max(self.ticks[i], 1), max(self.stance_ticks[i], 1)
            rows.append(
                f"{name:<10}{int(self.ticks[i]):>7}{np.sqrt(self.v_sq[i] / n):>9.3f}"
                f"{np.sqrt(self.v_true_sq[i] / n):>9.3f}{np.sqrt(self.h_sq[i] / ns):>9.4f}"
                f"{self.tilt_sum[i] / n:>11.2f}{self.tilt_max[i]:>10.2f}"
                f"{100 * self.contact_hits[i] / n:>9.1f}{self.falls[i]:>7}"
            )
        return "\n".join(rows)


def simulate(
    seconds: float, robots: int, seed: int, noise_scale: float, threads: int = 1,
    params: EstimatorParams = EstimatorParams(),
) -> tuple[Scores, float]:
    """Run every motion on `robots` robots; returns the scores and the estimator's ms per tick."""
    from lta_sim.backend import MujocoBackend   # MuJoCo only for this path

    kind = np.repeat(np.arange(len(MOTIONS)), robots)
    n = len(kind)
    backend = MujocoBackend(num_envs=n, seed=seed, threads=threads)
    estimator = StateEstimator(n, backend.control_dt, params)
    rng = np.random.default_rng(seed)
    scores = Scores(MOTIONS)
    is_ = {name: kind == MOTIONS.index(name) for name in MOTIONS}
    kp = np.where(is_["sag"], KP, HOLD_KP)
    kd = np.where(is_["sag"], KD, HOLD_KD)
    push_tick = int(round(PUSH_PERIOD / backend.control_dt))
    drop_tick = int(round(DROP_PERIOD / backend.control_dt))
    first = int(round(FIRST_EVENT / backend.control_dt))
    steps, spent = int(round(seconds / backend.control_dt)), 0.0

    backend.reset()
    for tick in range(steps):
        t = tick * backend.control_dt
        if tick >= first and (tick - first) % push_tick == 0:
            ids = np.flatnonzero(is_["push"])
            heading = rng.uniform(0, 2 * np.pi, len(ids))
            kick = PUSH_SPEED * np.stack([np.cos(heading), np.sin(heading), np.zeros(len(ids))], 1)
            backend.push(ids, kick, rng.uniform(-PUSH_SPIN, PUSH_SPIN, (len(ids), 3)))
        if tick >= first and (tick - first) % drop_tick == 0:
            backend.set_base_height(np.flatnonzero(is_["drop"]), DROP_HEIGHT)

        q_target = np.tile(NOMINAL_Q, (n, 1))
        wave = np.sin(2 * np.pi * SWEEP_FREQUENCY * t + SWEEP_LEG_PHASE[:, None])   # (4, 3)
        q_target[is_["sweep"]] += (SWEEP_AMPLITUDE * wave).reshape(NUM_JOINTS)
        sensor, truth = backend.step(q_target, kp, kd)

        noisy = add_sensor_noise(sensor, rng, noise_scale)
        start = time.perf_counter()
        estimate, _ = estimator.update(noisy)
        spent += time.perf_counter() - start

        ref = Reference(truth.base_linear_velocity_body, truth.base_height, truth.gravity_body,
                        truth.foot_contact)
        scores.add(kind, estimate, ref, estimate.valid & ~truth.fallen)
        if truth.fallen.any():
            fallen = np.flatnonzero(truth.fallen)
            np.add.at(scores.falls, kind[fallen], 1)
            backend.reset(env_ids=fallen)
            estimator.reset(fallen)
    backend.close()
    return scores, 1e3 * spent / max(steps, 1)


def read_mcap(path: str) -> tuple[list, list]:
    """Time-ordered (SensorState, SimGroundTruth) messages paired by header stamp."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    found = {topics.SENSOR_STATE: {}, topics.GROUND_TRUTH: {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(found)):
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            found[channel.topic][stamp] = msg
    stamps = sorted(set(found[topics.SENSOR_STATE]) & set(found[topics.GROUND_TRUTH]))
    return [found[topics.SENSOR_STATE][s] for s in stamps], [found[topics.GROUND_TRUTH][s] for s in stamps]


def replay(sensors: list, truths: list, noise_scale: float, seed: int) -> tuple[Scores, float]:
    """Run one estimator over recorded messages; returns the scores and the period it used."""
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in sensors])
    dt = float(np.median(np.diff(stamps))) if len(stamps) > 1 else CONTROL_DT
    estimator = StateEstimator(1, dt)
    rng = np.random.default_rng(seed)
    scores = Scores(("recording",))
    episode, fallen = None, False
    for msg, gt in zip(sensors, truths):
        if gt.episode != episode:
            estimator.reset()
            episode = gt.episode
        scores.falls[0] += int(gt.fallen and not fallen)
        fallen = gt.fallen
        sensor = SensorData(
            **{name: np.asarray(getattr(msg, name), dtype=float)[None]
               for name in ("gyro", "accelerometer", "q", "q_dot", "tau", "foot_force")}
        )
        estimate, _ = estimator.update(add_sensor_noise(sensor, rng, noise_scale))
        o = gt.base_pose.orientation
        v = gt.base_linear_velocity_body
        ref = Reference(
            v_body=np.array([[v.x, v.y, v.z]]),
            height=np.array([gt.base_height]),
            gravity_body=quat_to_matrix(np.array([[o.w, o.x, o.y, o.z]]))[:, 2, :],
            contact=np.array([gt.foot_contact], dtype=bool),
        )
        scores.add(np.zeros(1, dtype=int), estimate, ref, estimate.valid & ~np.array([fallen]))
    return scores, dt


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--mcap", help="replay this recording instead of simulating")
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated time per motion")
    parser.add_argument("--robots", type=int, default=4, help="robots per motion")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="MuJoCo threads")
    parser.add_argument("--noise-scale", type=float, default=None,
                        help="times the Table 4 noise (default 1 when simulating, 0 for --mcap)")
    args = parser.parse_args(argv)

    if args.mcap:
        noise = 0.0 if args.noise_scale is None else args.noise_scale
        sensors, truths = read_mcap(args.mcap)
        if not sensors:
            raise SystemExit(f"{args.mcap}: no {topics.SENSOR_STATE} and {topics.GROUND_TRUTH} with equal stamps")
        scores, dt = replay(sensors, truths, noise, args.seed)
        print(f"{args.mcap}: {len(sensors)} paired samples, dt {dt * 1e3:.1f} ms, "
              f"noise x{noise:g}")
    else:
        noise = 1.0 if args.noise_scale is None else args.noise_scale
        scores, ms = simulate(args.seconds, args.robots, args.seed, noise, args.threads)
        print(f"{args.seconds:g} s x {args.robots} robots per motion, Table 4 noise x{noise:g}, "
              f"estimator {ms:.2f} ms per tick for {args.robots * len(MOTIONS)} robots")
    print(scores.table())


if __name__ == "__main__":
    main()
