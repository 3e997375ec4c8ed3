"""The paper's biomechanics gait-transition metrics, batched (arrays shaped (N, ...)).

Methods, "Biomechanics Gait Transition Metrics". Training rewards (π_L, π_G), evaluation and the
offline analysis all call these functions; none keeps hidden state except ``ExternalWork``,
which sums over the running gait cycle as the paper defines it.
"""

from __future__ import annotations

import numpy as np

from lta_bgs.gaits import STAND
from lta_core import constants

UPRIGHT = np.array([0.0, 0.0, 1.0])


def psi(x: np.ndarray) -> np.ndarray:
    """ψ(x) = 1 - tanh(x²): maps a non-negative error to (0, 1], 1 at zero (Locomotion Policy)."""
    return 1.0 - np.tanh(np.square(x))


def power(tau: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """P = Σ_i max(τ_i q̇_i + 0.3 τ_i², 0) [W]: CoT's numerator, the joint power with the heat-like
    adjustment term (Energy Efficiency eq.); defined at a zero command too."""
    return np.maximum(tau * q_dot + 0.3 * np.square(tau), 0.0).sum(axis=-1)


def cost_of_transport(tau: np.ndarray, q_dot: np.ndarray, v_cmd: np.ndarray,
                      mass: float = constants.TOTAL_MASS) -> np.ndarray:
    """CoT = Σ_i max(τ_i q̇_i + 0.3 τ_i², 0) / (m g |v|), v the commanded base velocity.

    Energy Efficiency eq.; NaN where |v_cmd| = 0 (the paper defines CoT only for |v_cmd| > 0).
    ``v_cmd`` is (N, 2) or (N, 3) [v_x, v_y(, ω_z)]; only the linear part sets the speed.
    """
    return cost_of_transport_from_power(power(tau, q_dot), v_cmd, mass)


def cost_of_transport_from_power(p: np.ndarray, v_cmd: np.ndarray, mass: float = constants.TOTAL_MASS) -> np.ndarray:
    """CoT = P / (m g |v_cmd|) from an already computed P (``power``); NaN where |v_cmd| = 0."""
    speed = np.linalg.norm(v_cmd[..., :2], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed > 0, p / (mass * constants.GRAVITY * speed), np.nan)


def torque_saturation(tau: np.ndarray, tau_limit: np.ndarray = constants.TORQUE_LIMIT) -> np.ndarray:
    """τ_% = |τ / τ_lim| / n: the mean joint torque as a fraction of its limit (Actuator-structural Forces)."""
    return np.abs(tau / tau_limit).mean(axis=-1)


def contact_error(contact: np.ndarray, contact_ref: np.ndarray) -> np.ndarray:
    """c_avg_err = |c_err| / 4: the fraction of feet whose contact differs from the reference (Stability)."""
    return (np.asarray(contact, bool) != np.asarray(contact_ref, bool)).mean(axis=-1)


def velocity_error(v_body: np.ndarray, omega_z: np.ndarray, v_cmd: np.ndarray) -> np.ndarray:
    """‖v_B - v_cmd‖ over [v_x, v_y, ω_z] (the r_vcmd error, Locomotion Policy eq. veltrackrew)."""
    actual = np.concatenate([v_body[..., :2], omega_z[..., None]], axis=-1)
    return np.linalg.norm(actual - v_cmd, axis=-1)


def axis_errors(v_actual: np.ndarray, v_cmd: np.ndarray) -> np.ndarray:
    """|v - v_cmd| of each of [v_x, v_y, ω_z], (..., 3): Figure 3a's x, y and yaw velocity errors."""
    return np.abs(v_actual - v_cmd)


def cmd_err(v_actual: np.ndarray, v_cmd: np.ndarray) -> np.ndarray:
    """Figure 3a's cmd_err, the sum of the x, y and yaw velocity errors, from (..., 3) [v_x, v_y, ω_z]."""
    return axis_errors(v_actual, v_cmd).sum(axis=-1)


def stability_error(gravity_body: np.ndarray) -> np.ndarray:
    """‖α R_B − α R_B^des‖ for a level desired base: the world z axis seen from the body, minus upright."""
    return np.linalg.norm(gravity_body - UPRIGHT, axis=-1)


def mechanical_energy(mass: float, inertia: np.ndarray, v_world: np.ndarray, omega_body: np.ndarray,
                      height: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic (linear incl. lateral and vertical, plus angular) and potential energy of the base [J]."""
    kinetic = 0.5 * mass * np.square(v_world).sum(axis=-1) + 0.5 * np.einsum(
        "ni,ij,nj->n", omega_body, inertia, omega_body)
    potential = mass * constants.GRAVITY * height
    return kinetic, potential


class ExternalWork:
    """W_ext = Σ over the current gait cycle of (ΔE_k − ΔE_p) (Mechanical Work Efficiency).

    ``update`` takes the energies of this tick and a mask of robots whose gait cycle restarts
    (the leading leg's phase wrapped), and returns the sum of the cycle that is running.
    """

    def __init__(self, num_envs: int) -> None:
        self.kinetic = np.full(num_envs, np.nan)
        self.potential = np.full(num_envs, np.nan)
        self.total = np.zeros(num_envs)

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        ids = slice(None) if env_ids is None else env_ids
        self.kinetic[ids] = np.nan
        self.potential[ids] = np.nan
        self.total[ids] = 0.0

    def update(self, kinetic: np.ndarray, potential: np.ndarray, cycle_restart: np.ndarray) -> np.ndarray:
        delta = (kinetic - self.kinetic) - (potential - self.potential)
        delta = np.where(np.isnan(delta), 0.0, delta)  # first tick after a reset
        self.total = np.where(cycle_restart, 0.0, self.total) + delta
        self.kinetic, self.potential = kinetic.copy(), potential.copy()
        return self.total.copy()


class TickMetrics:
    """The four metrics of each control tick for N robots, from the training env's step record
    (``env.StepRecord``: sensor, truth, reference, v_cmd): CoT (NaN at a zero command), its power P,
    τ_%, contact error and W_ext over the running gait cycle, which restarts when the leading leg's
    phase wraps, and on every tick of a settled stand: stand has no cycle (its clock holds), so
    a robot that stopped would otherwise carry its deceleration in W_ext for as long as it stands.
    ``last_phase`` (N,): that phase before the first tick."""

    def __init__(self, last_phase: np.ndarray) -> None:
        self.last_phase = np.array(last_phase, dtype=float)
        self.work = ExternalWork(len(self.last_phase))

    def reset(self, env_ids: np.ndarray, phase: np.ndarray) -> None:
        """Robots ``env_ids`` start an episode with the leading leg at ``phase``."""
        self.work.reset(env_ids)
        self.last_phase[env_ids] = phase

    def update(self, step) -> dict[str, np.ndarray]:
        truth, sensor, ref = step.truth, step.sensor, step.reference
        kinetic, potential = mechanical_energy(constants.TOTAL_MASS, constants.TRUNK_INERTIA,
                                               truth.base_linear_velocity, truth.base_angular_velocity,
                                               truth.base_height)
        restart = (ref.phase[:, 0] < self.last_phase) | ((ref.gait == STAND) & ~ref.in_transition)
        self.last_phase = ref.phase[:, 0].copy()
        with np.errstate(invalid="ignore", divide="ignore"):
            p = power(sensor.tau, sensor.q_dot)
            cot = cost_of_transport_from_power(p, step.v_cmd)   # P once: CoT is P / (m g |v_cmd|)
        return {"cot": cot, "power": p,
                "torque_saturation": torque_saturation(sensor.tau),
                "contact_error": contact_error(truth.foot_contact, ref.contact_ref),
                "external_work": self.work.update(kinetic, potential, restart)}
