"""The state estimator core: sigma -> s for N robots (paper, Methods "Policy Training" and
"Locomotion Policy").

    s = [gravity_body (3), q (12), omega_B (3), q_dot (12), v_B (3), z_B (1), tau (12), c (4)]

Composition, once per control period dt:
1. contact c from foot forces with hysteresis, optionally fused with a gait prior (contact.py);
2. attitude from gyro and accelerometer, Mahony's complementary filter (orientation.py);
3. base velocity and height from IMU acceleration and stance-leg kinematics, a linear Kalman
   filter after MIT Cheetah 3's (velocity_kf.py, kinematics.py).
q, q_dot and tau are the measurements passed through; omega_B is the gyro less its estimated
bias. z_B is the height above the ground under the stance feet.

A robot is invalid for ``converge_ticks`` updates after a reset. Non-finite sensor values, or a
filter state that turns non-finite or leaves physical bounds, reset that robot alone: it is
marked invalid, its output holds safe defaults (upright, at rest, nominal height, no contact,
the finite measurements) and the update's diagnostics name it and the reason. Its next fully
finite sample starts it again. ``in_start_up`` tells the two kinds of invalid apart: converging
after an episode reset (the robot spawned at rest and the filters run from the episode's first
finite sample, which π_L may act on, as it does in training), or lost (a failure, or no finite
sample yet), which it may not.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lta_estimator.contact import ContactDetector, ContactParams
from lta_estimator.kinematics import forward_kinematics
from lta_estimator.orientation import MahonyFilter, OrientationParams
from lta_core.rotations import cross, quat_to_matrix
from lta_estimator.velocity_kf import VelocityKF, VelocityKFParams
from lta_core.constants import CONTROL_DT, FOOT_RADIUS, GRAVITY, NOMINAL_BASE_HEIGHT, NOMINAL_Q
from lta_core.state import SensorData, advance_only

# Names and sizes of s, in the paper's order; slices of the (N, 50) vector follow it.
STATE_LAYOUT = (
    ("gravity_body", 3),
    ("q", 12),
    ("omega_body", 3),
    ("q_dot", 12),
    ("v_body", 3),
    ("base_height", 1),
    ("tau", 12),
    ("contact", 4),
)
STATE_DIM = sum(size for _, size in STATE_LAYOUT)

# What replaces a non-finite sensor value, so the outputs of a reset robot stay finite.
_SENSOR_DEFAULTS = {
    "gyro": 0.0,
    "accelerometer": 0.0,
    "q": NOMINAL_Q,
    "q_dot": 0.0,
    "tau": 0.0,
    "foot_force": 0.0,
}


@dataclass(frozen=True)
class EstimatorParams:
    orientation: OrientationParams = field(default_factory=OrientationParams)
    velocity: VelocityKFParams = field(default_factory=VelocityKFParams)
    contact: ContactParams = field(default_factory=ContactParams)
    converge_ticks: int = 50       # updates after a reset before the estimate is valid [-]
    max_speed: float = 20.0        # a faster base velocity estimate has diverged [m/s]
    max_height: float = 10.0       # so has a height estimate beyond +- this [m]


@dataclass(frozen=True)
class EstimatedState:
    """s for N robots, by name, plus the attitude and the validity flag."""

    gravity_body: np.ndarray    # (N, 3) world z axis in the body frame, alpha R_B^T
    q: np.ndarray               # (N, 12) [rad]
    omega_body: np.ndarray      # (N, 3) [rad/s]
    q_dot: np.ndarray           # (N, 12) [rad/s]
    v_body: np.ndarray          # (N, 3) base linear velocity, body frame [m/s]
    base_height: np.ndarray     # (N,) above the ground under the stance feet [m]
    tau: np.ndarray             # (N, 12) [N m]
    contact: np.ndarray         # (N, 4) bool
    orientation: np.ndarray     # (N, 4) w, x, y, z, world <- body; yaw drifts
    valid: np.ndarray           # (N,) bool

    def vector(self) -> np.ndarray:
        """s as (N, 50) floats in STATE_LAYOUT order."""
        parts = [np.asarray(getattr(self, name), dtype=float) for name, _ in STATE_LAYOUT]
        return np.concatenate([part.reshape(len(self.valid), -1) for part in parts], axis=1)


# Where s comes from: the estimator, or the simulator's truth (the no_se ablation's training).
ESTIMATOR, TRUTH = STATE_SOURCES = ("estimator", "truth")


def truth_state(sensor: SensorData, orientation: np.ndarray, omega_body: np.ndarray, v_body: np.ndarray,
                base_height: np.ndarray, contact: np.ndarray) -> EstimatedState:
    """s from simulator truth for the ``no_se`` ablation (π_L without the estimator), in one place
    for the training env and the estimator node's ``source:=truth``: the joints as sensed, the
    base's attitude (w, x, y, z, world <- body), body rates and velocity, height and contacts as
    the simulator has them; gravity in the body frame as the simulator backend derives it."""
    orientation = np.asarray(orientation, dtype=float)
    return EstimatedState(
        gravity_body=quat_to_matrix(orientation)[:, 2, :], q=sensor.q, omega_body=omega_body,
        q_dot=sensor.q_dot, v_body=v_body, base_height=base_height, tau=sensor.tau,
        contact=np.asarray(contact, dtype=bool), orientation=orientation, valid=np.ones(len(orientation), dtype=bool),
    )


@dataclass(frozen=True)
class EstimatorDiagnostics:
    """Robots an update reset on its own, and why: for the node to log."""

    reset_ids: np.ndarray       # (K,) int
    reasons: tuple[str, ...]    # (K,) one line per reset robot


class StateEstimator:
    """Batched sigma -> s; every robot needs an update() after construction or reset()."""

    def __init__(
        self, num_envs: int, dt: float = CONTROL_DT, params: EstimatorParams = EstimatorParams()
    ):
        self.num_envs = num_envs
        self.dt = dt
        self.params = params
        self.attitude = MahonyFilter(num_envs, dt, params.orientation)
        self.kf = VelocityKF(num_envs, dt, params.velocity)
        self.contacts = ContactDetector(num_envs, params.contact)
        self._needs_start = np.ones(num_envs, dtype=bool)
        self._ticks = np.zeros(num_envs, dtype=int)
        self._episode_start = np.ones(num_envs, dtype=bool)   # no failure since the episode began
        self.reset()

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """Forget the robots env_ids (all if None); each restarts from its next sample."""
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[slice(None) if env_ids is None else env_ids] = True
        self._clear(mask)
        self._episode_start[mask] = True

    def in_start_up(self) -> np.ndarray:
        """(N,) the robots converging after an episode reset, as of the last update: started from
        the episode's first finite sample, not yet valid, no failure since. False for a valid robot
        and for a lost one (a failure, or no finite sample yet) until it is valid again."""
        return self._episode_start & ~self._needs_start & (self._ticks < self.params.converge_ticks)

    def update(
        self, sensor: SensorData, contact_prior: np.ndarray | None = None, active: np.ndarray | None = None
    ) -> tuple[EstimatedState, EstimatorDiagnostics]:
        """Estimate s from one sample of sigma.

        contact_prior: optional (N, 4) stance probability from a gait scheduler, in [0, 1].
        active: optional (N,) bool: only these robots take the sample; the output's other rows
        are to be discarded (a training env's first sample after a reset).
        """
        if active is not None:
            return advance_only(active, self._filter_state(), lambda: self.update(sensor, contact_prior))
        values, bad_fields = _sanitise(sensor)
        bad_input = np.any(list(bad_fields.values()), axis=0)
        if contact_prior is not None:
            contact_prior = np.where(np.isfinite(contact_prior), contact_prior, 0.5)

        # A robot fed absurd but finite values may overflow; it is caught and reset below.
        with np.errstate(over="ignore", invalid="ignore"):
            contact, rot = self._filter(values, ~bad_input, contact_prior)
            bad_state = ~(
                np.isfinite(self.attitude.quaternion).all(axis=1)
                & np.isfinite(self.attitude.bias).all(axis=1)
                & np.isfinite(self.kf.P).all(axis=(1, 2))
                & (np.linalg.norm(self.kf.x[:, :3], axis=1) < self.params.max_speed)
                & (np.abs(self.kf.x[:, 3]) < self.params.max_height)
            )
        failed = bad_input | bad_state
        self._ticks += 1
        if failed.any():
            self._clear(failed)
            rot = quat_to_matrix(self.attitude.quaternion)  # the cleared robots restart upright
        diagnostics = _diagnose(failed, bad_fields)

        state = EstimatedState(
            gravity_body=rot[:, 2, :].copy(),
            q=values["q"],
            omega_body=values["gyro"] - self.attitude.bias,
            q_dot=values["q_dot"],
            v_body=np.einsum("nji,nj->ni", rot, self.kf.x[:, :3]),
            base_height=self.kf.x[:, 3].copy(),
            tau=values["tau"],
            contact=contact & ~failed[:, None],
            orientation=self.attitude.quaternion.copy(),
            valid=(self._ticks >= self.params.converge_ticks) & ~self._needs_start,
        )
        return state, diagnostics

    def _filter_state(self) -> list[tuple[object, str]]:
        """Every per-robot array the filters carry from one update to the next."""
        return [(self.attitude, "quaternion"), (self.attitude, "bias"), (self.kf, "x"), (self.kf, "P"),
                (self.contacts, "contact"), (self.contacts, "stance_ticks"),
                (self, "_needs_start"), (self, "_ticks"), (self, "_episode_start")]

    def _filter(
        self, values: dict[str, np.ndarray], good: np.ndarray, contact_prior: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray]:
        """One period of the three filters; robots awaiting a start with good input start first.

        Returns the contact state (N, 4) and the base rotation matrices (N, 3, 3) after the update.
        """
        feet, jac = forward_kinematics(values["q"])
        start = self._needs_start & good
        if start.any():
            self._start(start, values, feet)

        contact = self.contacts.update(values["foot_force"], contact_prior)
        omega = self.attitude.update(values["gyro"], values["accelerometer"])
        rot = quat_to_matrix(self.attitude.quaternion)

        self.kf.predict(np.einsum("nij,nj->ni", rot, values["accelerometer"]) - [0.0, 0.0, GRAVITY])
        feet_world = np.einsum("nij,nlj->nli", rot, feet)
        foot_rate = cross(omega[:, None, :], feet) + np.einsum(
            "nlij,nlj->nli", jac, values["q_dot"].reshape(-1, 4, 3)
        )
        height_trust, velocity_trust = self.contacts.trust(values["foot_force"])
        self.kf.update(
            foot_velocity=-np.einsum("nij,nlj->nli", rot, foot_rate),
            foot_height=FOOT_RADIUS - feet_world[..., 2],
            velocity_trust=velocity_trust,
            height_trust=height_trust,
        )
        return contact, rot

    def _start(self, mask: np.ndarray, values: dict[str, np.ndarray], feet: np.ndarray) -> None:
        """Initialise the masked robots from their first finite sample."""
        self.attitude.reset(mask, values["accelerometer"])
        self.contacts.reset(mask)
        rot = quat_to_matrix(self.attitude.quaternion)
        heights = FOOT_RADIUS - np.einsum("nj,nlj->nl", rot[:, 2, :], feet)
        # Average over the loaded feet; over all four if none is (the robot starts in the air).
        loaded = values["foot_force"] > self.params.contact.force_on
        weights = np.where(loaded.any(axis=1, keepdims=True), loaded, True)
        self.kf.reset(mask, np.sum(weights * heights, axis=1) / np.sum(weights, axis=1))
        self._ticks[mask] = 0
        self._needs_start[mask] = False

    def _clear(self, mask: np.ndarray) -> None:
        """Put the masked robots into the safe default state until their next start."""
        self.attitude.reset(mask, np.zeros((self.num_envs, 3)))
        self.contacts.reset(mask)
        self.kf.reset(mask, np.full(self.num_envs, NOMINAL_BASE_HEIGHT))
        self._ticks[mask] = 0
        self._needs_start[mask] = True
        self._episode_start[mask] = False   # reset() sets it again for a new episode


def _sanitise(sensor: SensorData) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Sensor arrays with non-finite entries replaced, and per field which robots had any."""
    values, bad = {}, {}
    for name, default in _SENSOR_DEFAULTS.items():
        raw = np.asarray(getattr(sensor, name), dtype=float)
        finite = np.isfinite(raw)
        values[name] = np.where(finite, raw, default)
        bad[name] = ~finite.all(axis=1)
    return values, bad


def _diagnose(failed: np.ndarray, bad_fields: dict[str, np.ndarray]) -> EstimatorDiagnostics:
    ids = np.flatnonzero(failed)
    reasons = []
    for i in ids:  # only the robots that failed, not the hot path
        fields = [name for name, bad in bad_fields.items() if bad[i]]
        reasons.append(
            f"non-finite sensor input: {', '.join(fields)}"
            if fields
            else "filter state non-finite or out of bounds"
        )
    return EstimatorDiagnostics(reset_ids=ids, reasons=tuple(reasons))
